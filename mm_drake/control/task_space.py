"""The task-space control law of the paper's Section 4 (eqs. 10-11), in one scalar-generic
implementation.

The controller closes two loops around the reduced dynamics of eq. 8,
``q̇ = S(q) η``, ``M(q) η̇ + m(q, η) = Sᵀ E τ``:

- inner loop, inverse dynamics (computed torque, eq. 9): ``τ = (Sᵀ E)⁻¹ (m(q, η) + M(q) a)``
  makes ``η̇ = a`` when the controller's model of M, m and E is the plant's;
- outer loop, resolved acceleration in task space (eq. 11): with ``r̈ = B η̇ + Ḃ η``,

      a = B⁺ (r̈_d − Ḃ η + K_d (ṙ_d − B η) + K_p r̃) + (I − B⁺ B) a_null,

  ``r̃ = r_d − r`` (angular coordinates wrapped to (−π, π]), so that, where B has full row rank
  and B⁺ is an exact right inverse, the task error obeys eq. 10:
  ``r̃̈ + K_d r̃̇ + K_p r̃ = 0``.

In general the task posture gives the error e, its rate ė = c − B̃ η and ``h = d/dt ė`` at
η̇ = 0 (``TaskPosture.CalcErrorTerms``), so that ``ë = h − B̃ η̇``; the law solves
``B̃ a = h + K_d ė + K_p e`` and eq. 10 holds exactly in e. Every task but one has e = r̃,
B̃ = B, h = r̈_d − Ḃ η (the formula above). The 6-D task ``"pose_so3"`` has
``e = (p_d − p_WE, Log(R_d R_WEᵀ))`` and ``B̃ = blockdiag(I, J_l(e_R)⁻¹ R_e) B``; its ``B̃ a = v``
is solved as ``B a = blockdiag(I, R_eᵀ J_l(e_R)) v`` (the same solutions: T is invertible), so
the damping, the manipulability and the null space below are B's
(``mm_drake.kinematics.tasks.PoseSO3``).

Singularity robustness. B⁺ is the damped least-squares inverse
``B⁺ = Bᵀ (B Bᵀ + λ² I)⁻¹`` with the damping of Nakamura and Hanafusa (1986):
``λ² = λ_max² (1 − w/w_0)²`` when the manipulability ``w = √det(B Bᵀ)`` is below ``w_0``, else
``λ² = 0`` (so away from singularities B⁺ is the exact Moore-Penrose right inverse and eq. 10
holds exactly). For the paper's robot with the planar-pose task, ``w = √2 a4 |cos θ4|``
(Cauchy-Binet: the φ̇ and θ̇4 columns of B are equal, and the two non-zero 3 × 3 minors are
both ``a4 cos θ4``), at most ``√2 · 0.150 = 0.212``; B loses rank at θ4 = ±π/2 (link 4
perpendicular to the heading, where no actuator moves the end effector along link 4 at fixed
yaw). The defaults :data:`DEFAULT_DAMPING_THRESHOLD` ``w_0 = 0.03`` (|θ4| within 8.1° of ±π/2)
and :data:`DEFAULT_MAX_DAMPING` ``λ_max = 0.03`` are chosen from B's singular values: at
``w = w_0`` the smallest one is ``σ_min = 0.017`` (σ_min ≈ w / 1.75 near the singularity), so
the exact inverse would already amplify the weak direction's command by 1/σ_min = 58 there, and
it is unbounded at the singularity. With the damping, the weak direction's gain
``σ/(σ² + λ²)`` peaks at 63 just inside the zone (w = 0.026, λ² still small) and falls to 0 at
the singularity: the command in the direction the robot cannot move is dropped smoothly instead
of amplified. (A λ_max of the order of σ_min at w_0 makes the damping take over within the
zone; much larger values would degrade tracking far from the singularity's neighbourhood.)

Null space. With p < m the task leaves ``m − p`` actuator-velocity directions free (for the
paper's robot, the self-motion "turn the base one way, joint 4 the other"). ``a_null`` is

- ``"manipulability"`` (the default): see below;
- ``"damping"``: ``a_null = −k_null η``, which damps the self-motion velocity with
  rate ``k_null`` (an eigenvalue ``−k_null`` of the linearized closed loop per null-space
  dimension); the self-motion position is left free (eigenvalue 0);
- ``"manipulability"``: ``a_null = k_w Sᵀ ∇_q w − k_null η``, a gradient ascent of w that turns
  the redundancy against the singularity. The gradient is closed form: by Jacobi's formula with
  the adjugate (finite at the singularity), ``(Sᵀ ∇_q w²)_j = 2 Σ_ab (adj(B Bᵀ) B)_ab (D_j B)_ab``
  with ``D_j B = Σ_k ∂B/∂q_k S_kj`` the derivative of B along actuator direction j, computed
  by forward-mode dual numbers through the model's own B = J_r S (exact, no step size);
  ``∇w = ∇(w²) /
  (2 √(w² + ε²))`` with ε = 1e-3 keeps it bounded where w = 0. Finite differences would need
  2n extra kinematics evaluations per call and an arbitrary step. Without this term (and with
  the default "damping"), the minimum-norm B⁺ splits every heading change equally between the
  base and joint 4 (φ̇ − θ̇4 stays 0), so θ4 follows the base's heading and a circling task
  drives the robot into θ4 = ±π/2, where the damped inverse then holds it (the singularity
  attracts: the command that would leave it is the one being damped). This is why the
  gradient is the default: with damping alone a 1 m circle ends with errors of decimetres;
- ``"none"``: ``a_null = 0`` (the self-motion velocity is then undamped);
- ``"joint_limits"``: ``a_null = −k_l Sᵀ ∇V(q) + k_m Sᵀ ∇ ½ log det(B Bᵀ + ε² I) − k_null η``,
  for a robot whose joints have limits (``position_limits``, e.g. ``robot.position_limits()``,
  the URDF's). ``V = ½ Σ_i d_i²`` with d_i the depth of q_i in the band of width
  ``β (upper_i − lower_i)`` next to its nearer limit (0 between the bands): in a band the
  projected term is a spring of stiffness k_l pushing the joint back toward the band's edge,
  and nothing elsewhere. Bands rather than a barrier that grows without bound at the limit:
  the push stays bounded (no stiff closed loop near a limit, no division by a vanishing
  distance), V is C¹ and its gradient costs one selection per joint; whether the joints then
  stay inside depends on the task leaving the null space enough room, which is asserted along
  the scenarios that use this mode. The manipulability term keeps the robot away from
  singularities, as ``"manipulability"`` does, but by the gradient of ``½ log det(B Bᵀ + ε² I)``:
  ``Σ_ab ((B Bᵀ + ε² I)⁻¹ B)_ab (D_j B)_ab``, one LDLᵀ factorization, with ``D_j B`` in closed
  form on the geometric Jacobian (``MobileManipulatorModel.BDirectionalDerivatives``: O(n) cross
  products per actuator direction) instead of the adjugate of B Bᵀ (for p = 6 thirty-six 5 × 5
  determinants) and a dual-number pass through B per direction. The log is also invariant to
  scaling B's rows (changing the task's units: metres against radians in a 6-D pose), which w
  is not. ``benchmarks/bench_tiago.py`` measures both on TIAGo.

Base against arm. The minimum-norm B⁺ splits a task motion between the base and the arm by the
actuators' units alone (for PR2 the base drives 3.3 m for a 0.48 m tool path). With
``actuator_weights`` W (m positive numbers, in the law's actuator order) B⁺ is the weighted
right inverse ``W⁻¹ Bᵀ (B W⁻¹ Bᵀ + λ² I)⁻¹``, the solution of B a = v nearest a_null in the
metric W: a weight of 10 on the base's actuators makes base motion ten times dearer than arm
motion, and the arm does more of the task. The null-space term and eq. 10 are unchanged
(``B B⁺ = I`` still holds where λ = 0); the manipulability and its damping stay B's own.
``MakeTaskSpaceLaw(..., base_weight=k)`` gives k to the base's actuators and 1 to the others.

One implementation. :meth:`TaskSpaceLaw.Acceleration` is the law on scalars of any kind; the
controller system runs it on AutoDiffXd (for ``Linearize``) and, for floats, runs the function
generated from it together with eq. 9 (``mm_drake.systems.controller``).

Structure and parameters. What shapes that generated code is the law's
:attr:`~TaskSpaceLaw.structure` (a :class:`LawStructure`: the null-space mode, which terms are
present, the zero pattern of the gains, which joints have limit bands, whether B⁺ is weighted);
its numbers — K_p, K_d, w_0, λ_max, k_null, k_w, k_m, k_l, the bands' edges, the inverse
weights — are its :attr:`~TaskSpaceLaw.parameters`, an argument of the generated function at
run time, so one function serves every gain set (``mm_drake.codegen.Generated``). The law's
implementation reads its numbers only from them: the law :meth:`~TaskSpaceLaw.WithParameters`
gives (traced) holds nothing else.

Units: SI (m, rad, s).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields, replace
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.control.gains import PredictedTaskEigenvalues, ValidateGain
from mm_drake.kinematics.algebra import (
    Adjugate,
    Det,
    Dot,
    FactorLDLT,
    MatVec,
    SolveLDLT,
    SolveSPD,
    Transpose,
)
from mm_drake.kinematics.model import MobileManipulatorModel
from mm_drake.kinematics.scalar import Dual, DualOf, Require, Select, Tangent
from mm_drake.validation import CheckedKeywords, CheckKeywords, NonNegative, Positive

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.kinematics.scalar import Scalar, ScalarKind

__all__ = [
    "DEFAULT_DAMPING_THRESHOLD",
    "DEFAULT_LIMIT_GAIN",
    "DEFAULT_LIMIT_MARGIN",
    "DEFAULT_LOG_MANIPULABILITY_GAIN",
    "DEFAULT_MANIPULABILITY_GAIN",
    "DEFAULT_MAX_DAMPING",
    "DEFAULT_NULL_SPACE",
    "DEFAULT_NULL_SPACE_DAMPING",
    "DampingSquared",
    "LawOptions",
    "LawStructure",
    "NULL_SPACE_MODES",
    "SingularTaskJacobianError",
    "SingularityDamping",
    "TaskSpaceLaw",
]

#: w_0: manipulability below which B⁺ is damped (see the module docstring).
DEFAULT_DAMPING_THRESHOLD = 0.03
#: λ_max: the damping at a singularity (w = 0).
DEFAULT_MAX_DAMPING = 0.03
#: k_null [1/s]: damping rate of the self-motion velocity.
DEFAULT_NULL_SPACE_DAMPING = 2.0
#: k_w [1/s² per unit of w]: gain of the manipulability gradient (null_space="manipulability").
DEFAULT_MANIPULABILITY_GAIN = 20.0
#: k_l [1/s²]: stiffness of the joint-limit bands (null_space="joint_limits").
DEFAULT_LIMIT_GAIN = 100.0
#: k_m [1/s²]: gain of ∇ ½ log det(B Bᵀ + ε² I) (null_space="joint_limits").
DEFAULT_LOG_MANIPULABILITY_GAIN = 2.0
#: β: width of each joint-limit band as a fraction of the joint's range.
DEFAULT_LIMIT_MARGIN = 0.1
#: Names accepted for ``null_space``.
NULL_SPACE_MODES = ("manipulability", "damping", "none", "joint_limits")
#: The default null-space term (see the module docstring for why).
DEFAULT_NULL_SPACE = "manipulability"

# ε of the regularized ∇w = ∇(w²) / (2 √(w² + ε²)).
_GRADIENT_EPSILON = 1e-3
# Without damping, B Bᵀ counts as singular when det(B Bᵀ) <= this times (tr(B Bᵀ) / p)^p.
_SINGULAR_RTOL = 1e-15


class SingularTaskJacobianError(ValueError):
    """B(q) Bᵀ cannot be inverted: the task Jacobian has lost rank and no damping applies."""


class SingularityDamping:
    """Nakamura-Hanafusa damping ``λ²(w) = λ_max² (1 − w/w_0)²`` for ``w < w_0``, else 0.

    Args:
        threshold: w_0 >= 0 (0 disables the damping: B⁺ is then the exact pseudo-inverse and a
            singular B is an error).
        max_damping: λ_max >= 0.
    """

    def __init__(self, threshold: float = DEFAULT_DAMPING_THRESHOLD,
                 max_damping: float = DEFAULT_MAX_DAMPING) -> None:
        self.threshold = NonNegative("damping threshold w_0", threshold, "manipulability")
        self.max_damping = NonNegative("max damping λ_max", max_damping, "B's units")

    @property
    def enabled(self) -> bool:
        return self.threshold > 0.0 and self.max_damping > 0.0

    def __call__(self, w: Scalar) -> Scalar:
        """λ² for a manipulability w (any scalar kind)."""
        if not self.enabled:
            return 0.0
        return DampingSquared(w, self.threshold, self.max_damping)

    def __repr__(self):
        return f"SingularityDamping(threshold={self.threshold!r}, max_damping={self.max_damping!r})"

    def __eq__(self, other):
        return (isinstance(other, SingularityDamping) and self.threshold == other.threshold
                and self.max_damping == other.max_damping)

    def __hash__(self):
        return hash((self.threshold, self.max_damping))


def _FrozenNumbers(name, value):
    """A vector or a pair of vectors as tuples of floats (None kept): what LawOptions holds, so
    that it compares, hashes and is written to a file as plain data."""
    if value is None:
        return None
    try:
        if name == "position_limits":
            lower, upper = value
            return (tuple(float(x) for x in np.asarray(lower, dtype=float).reshape(-1)),
                    tuple(float(x) for x in np.asarray(upper, dtype=float).reshape(-1)))
        return tuple(float(x) for x in np.asarray(value, dtype=float).reshape(-1))
    except (TypeError, ValueError):
        what = ("(lower, upper), two vectors of q's limits (±inf where there is none)"
                if name == "position_limits" else "one positive number per actuator")
        raise ValueError(f"LawOptions: {name} must be {what}; got {value!r}") from None


@CheckedKeywords
@dataclass(frozen=True)
class LawOptions:
    """Everything of the task-space law but its gains K_p and K_d: the one declaration of the
    law's options and their defaults, for :class:`TaskSpaceLaw`, the controller systems, a
    closed loop and a :class:`~mm_drake.scenarios.scenario.Scenario`. Frozen plain data: it
    compares, hashes, and goes to and from a file's table (:meth:`AsDict`, :meth:`FromDict`).

    Attributes:
        null_space: one of :data:`NULL_SPACE_MODES` (see the module docstring).
        null_space_damping: k_null >= 0 [1/s] (ignored for ``"none"``).
        manipulability_gain: k_w >= 0, for ``"manipulability"``.
        damping: the :class:`SingularityDamping` of B⁺ (also given as a table
            ``{"threshold": w_0, "max_damping": λ_max}``).
        position_limits: None or (lower, upper) of q, for ``"joint_limits"`` (a controller of
            a robot fills in the robot's joint limits when None).
        limit_gain: k_l >= 0 [1/s²], limit_margin: β in (0, 0.5), log_manipulability_gain:
            k_m >= 0 [1/s²], for ``"joint_limits"``.
        actuator_weights: None (the minimum-norm B⁺) or the weights W of the weighted right
            inverse, one per actuator of the law.
        base_weight: None or k > 0: the weights k for the base's actuators and 1 for the
            others (not with ``actuator_weights``).

    Raises:
        ValueError: an unknown option (naming the close valid ones), a bad value (naming the
            option, the value and what is expected).
    """

    null_space: str = DEFAULT_NULL_SPACE
    null_space_damping: float = DEFAULT_NULL_SPACE_DAMPING
    manipulability_gain: float = DEFAULT_MANIPULABILITY_GAIN
    damping: SingularityDamping = field(default_factory=lambda: SingularityDamping())
    position_limits: tuple | None = None
    limit_gain: float = DEFAULT_LIMIT_GAIN
    limit_margin: float = DEFAULT_LIMIT_MARGIN
    log_manipulability_gain: float = DEFAULT_LOG_MANIPULABILITY_GAIN
    actuator_weights: tuple | None = None
    base_weight: float | None = None

    def __post_init__(self):
        def Set(name, value):
            object.__setattr__(self, name, value)

        if self.null_space not in NULL_SPACE_MODES:
            raise ValueError(
                f"null_space must be one of {list(NULL_SPACE_MODES)}; got {self.null_space!r}")
        damping = self.damping
        if isinstance(damping, dict):
            CheckKeywords("LawOptions damping", damping, ("threshold", "max_damping"))
            damping = SingularityDamping(**damping)
        if damping is None:
            damping = SingularityDamping()
        if not isinstance(damping, SingularityDamping):
            raise ValueError(f"damping must be a SingularityDamping; got {type(damping).__name__}")
        Set("damping", damping)
        Set("null_space_damping", NonNegative("null_space_damping k_null",
                                              self.null_space_damping, "1/s"))
        Set("manipulability_gain", NonNegative("manipulability_gain k_w",
                                               self.manipulability_gain, "1/s^2"))
        Set("limit_gain", NonNegative("limit_gain k_l", self.limit_gain, "1/s^2"))
        Set("log_manipulability_gain", NonNegative("log_manipulability_gain k_m",
                                                   self.log_manipulability_gain, "1/s^2"))
        margin = NonNegative("limit_margin β", self.limit_margin, "of the joint's range")
        if not 0.0 < margin < 0.5:
            raise ValueError(f"limit_margin β must be in (0, 0.5) (a fraction of each joint's "
                             f"range); got {self.limit_margin!r}")
        Set("limit_margin", margin)
        Set("position_limits", _FrozenNumbers("position_limits", self.position_limits))
        Set("actuator_weights", _FrozenNumbers("actuator_weights", self.actuator_weights))
        if self.base_weight is not None:
            if self.actuator_weights is not None:
                raise ValueError("give base_weight or actuator_weights, not both")
            Set("base_weight", Positive("base_weight", self.base_weight,
                                        "(relative to the arm's actuators)"))

    @classmethod
    def Of(cls, options: LawOptions | None = None, **changes: object) -> LawOptions:
        """``options`` (default ``LawOptions()``) with the fields ``changes`` replaced: what a
        function taking both ``law_options=`` and the options as keywords builds."""
        if options is None:
            return cls(**changes)
        if not isinstance(options, LawOptions):
            raise ValueError(f"law_options must be a LawOptions; got {type(options).__name__}")
        return replace(options, **changes) if changes else options

    @staticmethod
    def Names() -> tuple[str, ...]:
        """The options' names, in order."""
        return tuple(f.name for f in fields(LawOptions))

    def AsDict(self) -> dict:
        """The options as plain data (the damping as a table), :meth:`FromDict`'s input."""
        data = {name: getattr(self, name) for name in self.Names()}
        data["damping"] = {"threshold": self.damping.threshold,
                           "max_damping": self.damping.max_damping}
        return data

    @classmethod
    def FromDict(cls, data: dict) -> LawOptions:
        """The options from a table of some of their fields (the rest default)."""
        if not isinstance(data, dict):
            raise ValueError(f"LawOptions: a table of the law's options expected; got {data!r}")
        return cls(**data)


def DampingSquared(w: Scalar, threshold: Scalar, max_damping: Scalar) -> Scalar:
    """``λ² = λ_max² (1 − w/w_0)²`` where ``w < w_0``, else 0 (w_0 > 0; scalars of any kind,
    the gains too: the law's generated code takes them at run time)."""
    u = 1.0 - w / threshold
    return Select(w < threshold, max_damping * max_damping * u * u, 0.0)


@dataclass(frozen=True)
class LawStructure:
    """What shapes a :class:`TaskSpaceLaw`'s generated code (its numbers are its parameters):
    two laws with equal structures share one generated function.

    Attributes:
        model: the model the law runs on (compared by identity).
        null_space: the null-space mode.
        angular: per task coordinate, whether it is an angle (its error wrapped).
        kp_pattern, kd_pattern: per entry of K_p and K_d (rows), whether it is not zero.
        damped: whether B⁺ is damped near singularities (w_0 > 0 and λ_max > 0).
        null_space_damped: whether ``−k_null η`` is part of a_null (k_null > 0).
        manipulability_gradient: whether ``k_w Sᵀ ∇w`` is (``"manipulability"``, k_w > 0).
        log_manipulability_gradient: whether ``k_m Sᵀ ∇ ½ log det(B Bᵀ + ε² I)`` is
            (``"joint_limits"``, k_m > 0).
        limit_bands: the coordinates of q with a joint-limit band (``"joint_limits"``).
        limit_push: whether the bands push (k_l > 0 and some band).
        weighted: whether B⁺ is the weighted right inverse.
    """

    model: MobileManipulatorModel = field(repr=False)
    null_space: str
    angular: tuple
    kp_pattern: tuple
    kd_pattern: tuple
    damped: bool
    null_space_damped: bool
    manipulability_gradient: bool
    log_manipulability_gradient: bool
    limit_bands: tuple
    limit_push: bool
    weighted: bool

    def __eq__(self, other):
        return (isinstance(other, LawStructure) and self.model is other.model
                and self._Fields() == other._Fields())

    def __hash__(self):
        return hash((id(self.model), self._Fields()))

    def _Fields(self):
        return (self.null_space, self.angular, self.kp_pattern, self.kd_pattern, self.damped,
                self.null_space_damped, self.manipulability_gradient,
                self.log_manipulability_gradient, self.limit_bands, self.limit_push,
                self.weighted)

    def NumParameters(self) -> int:
        """The length of a law's :attr:`~TaskSpaceLaw.parameters` of this structure."""
        nonzero = sum(sum(row) for row in self.kp_pattern) + sum(
            sum(row) for row in self.kd_pattern)
        weights = self.model.num_actuators() if self.weighted else 0
        return nonzero + len(_SCALAR_PARAMETERS) + 2 * len(self.limit_bands) + weights


# The law's scalar parameters, in the order of TaskSpaceLaw.parameters (after K_p and K_d).
_SCALAR_PARAMETERS = ("damping_threshold", "max_damping", "null_space_damping",
                      "manipulability_gain", "log_manipulability_gain", "limit_gain")


def _UnpackParameters(structure, values):
    """The law's numbers (floats or traced scalars) from its parameter vector: K_p and K_d as
    p × p rows (0.0 where the pattern is zero), the scalars, the bands (i, low, high), the
    inverse weights (None unless weighted)."""
    values = list(values)
    if len(values) != structure.NumParameters():
        raise ValueError(f"a task-space law of this structure has {structure.NumParameters()} "
                         f"parameters; got {len(values)}")
    it = iter(values)
    kp = [[next(it) if nz else 0.0 for nz in row] for row in structure.kp_pattern]
    kd = [[next(it) if nz else 0.0 for nz in row] for row in structure.kd_pattern]
    out = SimpleNamespace(kp=kp, kd=kd, **{name: next(it) for name in _SCALAR_PARAMETERS})
    out.bands = []
    for i in structure.limit_bands:
        low = next(it)
        out.bands.append((i, low, next(it)))
    out.inverse_weights = ([next(it) for _ in range(structure.model.num_actuators())]
                           if structure.weighted else None)
    return out


class TaskSpaceLaw:
    """Eq. 11 with the singularity damping and the null-space term, for one model and gains.

    Args:
        model: the ``MobileManipulatorModel`` (r, B, Ḃη, S).
        Kp, Kd: gains of eq. 10, each a scalar, a p-vector (diagonal) or a symmetric
            positive-definite p × p matrix.
        law_options: the :class:`LawOptions` (default ``LawOptions()``); ``options``, its
            fields as keywords, replace some of them (``null_space="joint_limits"``,
            ``position_limits=robot.position_limits()``, ...). ``position_limits`` are
            required for ``"joint_limits"``; ``actuator_weights`` (or ``base_weight``) are in
            the order of the law's actuator velocities.

    Attributes:
        options: the :class:`LawOptions` it was made with (what rebuilds it).
        structure: the :class:`LawStructure`, what shapes the law's generated code.
        parameters: its numbers as one tuple of floats (names: :meth:`ParameterNames`), the
            generated code's run-time parameters.

    Raises:
        ValueError: bad gains or options.
    """

    def __init__(self, model: MobileManipulatorModel, Kp: npt.ArrayLike, Kd: npt.ArrayLike,
                 law_options: LawOptions | None = None, **options: object) -> None:
        if not isinstance(model, MobileManipulatorModel):
            raise ValueError(f"model must be a MobileManipulatorModel; got {type(model).__name__}")
        options = LawOptions.Of(law_options, **options)
        p = model.num_task_coordinates()
        self.model = model
        self.options = options
        self.Kp = ValidateGain("Kp", Kp, p)
        self.Kd = ValidateGain("Kd", Kd, p)
        null_space, damping, margin = options.null_space, options.damping, options.limit_margin
        self.null_space_damping = 0.0 if null_space == "none" else options.null_space_damping
        self.position_limits = None
        bands = ()
        if null_space == "joint_limits":
            self.position_limits = _PositionLimits(model, options.position_limits)
            bands = _LimitBands(*self.position_limits, margin)
            if not bands:
                raise ValueError(
                    "null_space='joint_limits' needs a coordinate of q with two finite limits; "
                    f"position_limits give none for q = {list(model.position_names())} (the "
                    "robot's joints have no limits: use null_space='manipulability')")
        self.actuator_weights = None
        inverse_weights = None
        m = model.num_actuators()
        weights = options.actuator_weights
        if options.base_weight is not None:
            mb = model.base.num_actuators()
            weights = (options.base_weight,) * mb + (1.0,) * (m - mb)
        if weights is not None:
            weights = np.array(weights, dtype=float)
            if weights.shape != (m,) or not np.all(np.isfinite(weights)) or np.any(
                    weights <= 0.0):
                raise ValueError(
                    f"actuator_weights must be {m} positive finite numbers, one per actuator "
                    f"{list(model.actuator_velocity_names())}; got {options.actuator_weights!r}")
            if not np.all(weights == 1.0):
                self.actuator_weights = tuple(weights.tolist())
                inverse_weights = (1.0 / weights).tolist()
        self.structure = LawStructure(
            model=model, null_space=null_space,
            angular=tuple(bool(a) for a in model.task.angular),
            kp_pattern=tuple(tuple(bool(x != 0.0) for x in row) for row in self.Kp.tolist()),
            kd_pattern=tuple(tuple(bool(x != 0.0) for x in row) for row in self.Kd.tolist()),
            damped=damping.enabled, null_space_damped=self.null_space_damping > 0.0,
            manipulability_gradient=(null_space == "manipulability"
                                     and self.manipulability_gain > 0.0),
            log_manipulability_gradient=(null_space == "joint_limits"
                                         and self.log_manipulability_gain > 0.0),
            limit_bands=tuple(i for i, _, _ in bands),
            limit_push=bool(bands) and self.limit_gain > 0.0,
            weighted=inverse_weights is not None)
        numbers = [x for row in self.Kp.tolist() for x in row if x != 0.0]
        numbers += [x for row in self.Kd.tolist() for x in row if x != 0.0]
        numbers += [damping.threshold, damping.max_damping, self.null_space_damping,
                    self.manipulability_gain, self.log_manipulability_gain, self.limit_gain]
        numbers += [x for _, low, high in bands for x in (low, high)]
        numbers += inverse_weights or []
        self.parameters = tuple(float(x) for x in numbers)
        self._values = _UnpackParameters(self.structure, self.parameters)

    @classmethod
    def _Traced(cls, structure, values):
        """A law holding only ``structure`` and the numbers ``values`` (see
        :meth:`WithParameters`)."""
        law = cls.__new__(cls)
        law.model = structure.model
        law.structure = structure
        law._values = _UnpackParameters(structure, values)
        return law

    @property
    def code_structure(self) -> LawStructure:
        """What generated code of this law is keyed by: its :attr:`structure`."""
        return self.structure

    def WithParameters(self, values: Sequence[Scalar]) -> TaskSpaceLaw:
        """The law of this structure with the numbers ``values`` (its :attr:`parameters`'
        layout; floats or traced scalars, as the generated function takes them at run time).
        It holds only its model, structure and numbers: its methods of eqs. 10-11 work, its
        options and gains as attributes (``Kp``, ``damping``, ...) are not there."""
        return TaskSpaceLaw._Traced(self.structure, values)

    def ParameterNames(self) -> list[str]:
        """The names of :attr:`parameters`' entries, in order."""
        s = self.structure
        names = [f"Kp[{i},{j}]" for i, row in enumerate(s.kp_pattern)
                 for j, nz in enumerate(row) if nz]
        names += [f"Kd[{i},{j}]" for i, row in enumerate(s.kd_pattern)
                  for j, nz in enumerate(row) if nz]
        names += list(_SCALAR_PARAMETERS)
        q_names = self.model.position_names()
        names += [f"{edge}[{q_names[i]}]" for i in s.limit_bands
                  for edge in ("band_low", "band_high")]
        if s.weighted:
            names += [f"inverse_weight[{a}]" for a in self.model.actuator_velocity_names()]
        return names

    # The options as the law's own attributes, read from its options (one place holds them).
    @property
    def null_space(self) -> str:
        return self.options.null_space

    @property
    def manipulability_gain(self) -> float:
        return self.options.manipulability_gain

    @property
    def damping(self) -> SingularityDamping:
        return self.options.damping

    @property
    def limit_gain(self) -> float:
        return self.options.limit_gain

    @property
    def limit_margin(self) -> float:
        return self.options.limit_margin

    @property
    def log_manipulability_gain(self) -> float:
        return self.options.log_manipulability_gain

    @property
    def angular(self) -> tuple:
        """For each task coordinate, whether it is an angle (its error is wrapped)."""
        return self.structure.angular

    def Key(self) -> tuple:
        """The law's identity, hashable: its structure and its parameters (generated code is
        keyed by the structure alone: :attr:`code_structure`)."""
        return (self.structure, self.parameters)

    def PredictedTaskEigenvalues(self) -> np.ndarray:
        """The eigenvalues eq. 10 prescribes (see :func:`PredictedTaskEigenvalues`)."""
        return PredictedTaskEigenvalues(self.Kp, self.Kd)

    # ---- eq. 11 ------------------------------------------------------------------------------
    def Errors(self, q: Sequence[Scalar], eta: Sequence[Scalar], r_d: Sequence[Scalar],
               rdot_d: Sequence[Scalar], kind: ScalarKind
               ) -> tuple[list[Scalar], list[Scalar], Scalar, tuple]:
        """The task error and what eq. 11 computes from it, on scalars of ``kind``: returns
        (e (p), ė (p), w = √det(B Bᵀ), and the intermediate (r, B rows, Ḃη, G = B Bᵀ rows,
        det G)). e is r̃ = r_d − r (angles wrapped) and ė = ṙ_d − B η, except for the task
        ``"pose_so3"``: e = (p_d − p_WE, Log(R_d R_WEᵀ)) and its time derivative
        (``mm_drake.kinematics.tasks.PoseSO3``)."""
        e, ed, w, terms, _ = self._Terms(q, eta, r_d, rdot_d, None, kind)
        return e, ed, w, terms

    def _Terms(self, q, eta, r_d, rdot_d, rddot_d, kind):
        p = self.model.num_task_coordinates()
        e, ed, h, to_velocity, (r, B, bde) = self.model.TaskErrorTerms(q, eta, r_d, rdot_d,
                                                                       rddot_d, kind)
        G = [[Dot(B[i], B[j]) for j in range(p)] for i in range(p)]
        det = Det(G)
        positive = det > 0.0
        # w = √det G, 0 where det G <= 0 (both branches are evaluated: keep them finite).
        w = Select(positive, kind.sqrt(Select(positive, det, 1.0)), 0.0 * det)
        return e, ed, w, (r, B, bde, G, det), (h, to_velocity)

    def Acceleration(self, q: Sequence[Scalar], eta: Sequence[Scalar], r_d: Sequence[Scalar],
                     rdot_d: Sequence[Scalar], rddot_d: Sequence[Scalar], kind: ScalarKind
                     ) -> tuple[list[Scalar], list[Scalar], list[Scalar], Scalar, Scalar]:
        """The commanded actuator acceleration of eq. 11 and the quantities it passes through,
        on sequences of scalars of ``kind``: returns (a (m), e (p), ė (p), w, λ²) with e and ė
        the task error and its rate (:meth:`Errors`), w = √det(B Bᵀ) and λ² the damping.

        In general: with ``ë = h − B̃ η̇`` (``TaskPosture.CalcErrorTerms``), ``a`` solves
        ``B̃ a = h + K_d ė + K_p e`` (so ``ë + K_d ė + K_p e = 0``), as ``B a = u`` with u the
        task's map of that right-hand side (u = v, ``h = r̈_d − Ḃ η``, for every task but
        ``"pose_so3"``), by the damped pseudo-inverse, plus the null-space term."""
        model = self.model
        m, p = model.num_actuators(), model.num_task_coordinates()
        e, ed, w, (r, B, bde, G, det), (h, to_velocity) = self._Terms(q, eta, r_d, rdot_d,
                                                                       rddot_d, kind)
        s, values = self.structure, self._values
        v = [h[i] + Dot(values.kd[i], ed) + Dot(values.kp[i], e) for i in range(p)]
        if to_velocity is not None:
            v = to_velocity(v)
        lam2 = (DampingSquared(w, values.damping_threshold, values.max_damping) if s.damped
                else 0.0)
        a_null = None
        if s.null_space_damped:
            a_null = [-values.null_space_damping * x for x in eta]
        if s.manipulability_gradient:
            grad = self._ManipulabilityGradient(q, B, G, det, kind)
            kw = values.manipulability_gain
            a_null = [kw * g for g in grad] if a_null is None else [
                a_null[j] + kw * grad[j] for j in range(m)]
        if s.log_manipulability_gradient:
            grad = self._LogManipulabilityGradient(q, B, G, kind)
            km = values.log_manipulability_gain
            a_null = [km * g for g in grad] if a_null is None else [
                a_null[j] + km * grad[j] for j in range(m)]
        if s.limit_push:
            push = self._LimitGradient(q, kind)
            kl = values.limit_gain
            a_null = [-kl * g for g in push] if a_null is None else [
                a_null[j] - kl * push[j] for j in range(m)]
        # a = a_null + B⁺ (v − B a_null), B⁺ = Bᵀ (G + λ² I)⁻¹: the same as
        # B⁺ v + (I − B⁺ B) a_null without forming the projector.
        if a_null is not None:
            v = [v[i] - Dot(B[i], a_null) for i in range(p)]
        if not s.damped:
            mean = sum((G[i][i] for i in range(p)), 0.0) * (1.0 / p)
            Require(det > _SINGULAR_RTOL * mean**p, SingularTaskJacobianError,
                    "B(q) B(q)ᵀ is singular and the singularity damping is off (w_0 = 0 or "
                    "λ_max = 0); use a SingularityDamping with threshold > 0: det(B Bᵀ) =", det)
        if values.inverse_weights is None:
            BW, GW = B, G
        else:  # the weighted right inverse W⁻¹ Bᵀ (B W⁻¹ Bᵀ + λ² I)⁻¹
            inv = values.inverse_weights
            BW = [[x * c for x, c in zip(row, inv)] for row in B]
            GW = [[Dot(BW[i], B[j]) for j in range(p)] for i in range(p)]
        Gd = [[GW[i][j] + lam2 if i == j else GW[i][j] for j in range(p)] for i in range(p)]
        y = SolveSPD(Gd, v, SingularTaskJacobianError,
                     "B(q) B(q)ᵀ + λ² I (the task Jacobian B has lost rank)")
        a = MatVec(Transpose(BW), y)
        if a_null is not None:
            a = [a[j] + a_null[j] for j in range(m)]
        return a, e, ed, w, lam2

    def _ManipulabilityGradient(self, q, B, G, det, kind):
        """Sᵀ ∇_q w (m) with ∇w = ∇(w²) / (2 √(w² + ε²)) and, by Jacobi's formula,
        ``(Sᵀ ∇_q(w²))_j = 2 Σ_ab (adj(G) B)_ab (D_j B)_ab``, D_j B the derivative of B along
        S's column j (dual numbers through B = J_r S)."""
        model = self.model
        m, p = model.num_actuators(), model.num_task_coordinates()
        S = model.SRows(q, kind)
        dual = DualOf(kind)
        adj = Adjugate(G)
        H = [[Dot(adj[i], [B[k][j] for k in range(p)]) for j in range(m)] for i in range(p)]
        scale = 1.0 / kind.sqrt(det + _GRADIENT_EPSILON**2)
        grad = []
        for j in range(m):
            direction = [row[j] for row in S]
            B_dual = model.BRows([Dual(x, d) for x, d in zip(q, direction)], dual)
            total = 0.0
            for a_ in range(p):
                for b_ in range(m):
                    rate = Tangent(B_dual[a_][b_])
                    if not (isinstance(rate, float) and rate == 0.0):
                        total = total + H[a_][b_] * rate
            grad.append(total * scale)
        return grad

    def _LogManipulabilityGradient(self, q, B, G, kind):
        """Sᵀ ∇_q ½ log det(B Bᵀ + ε² I) (m): ``tr((G + ε² I)⁻¹ B (D_j B)ᵀ)`` per actuator
        direction j, one LDLᵀ factorization and the model's D_j B (closed form on the geometric
        Jacobian, ``MobileManipulatorModel.BDirectionalDerivatives``)."""
        model = self.model
        m, p = model.num_actuators(), model.num_task_coordinates()
        eps2 = _GRADIENT_EPSILON**2
        factors = FactorLDLT([[G[i][j] + eps2 if i == j else G[i][j] for j in range(p)]
                              for i in range(p)], SingularTaskJacobianError,
                             "B(q) B(q)ᵀ + ε² I")
        K = Transpose([SolveLDLT(factors, [B[a][b] for a in range(p)]) for b in range(m)])
        grad = []
        for DB in model.BDirectionalDerivatives(q, kind):
            grad.append(sum((Dot(K[a], DB[a]) for a in range(p)), 0.0))
        return grad

    def _LimitGradient(self, q, kind):
        """Sᵀ ∇_q V(q) (m) of the limit potential ``V = ½ Σ_i d_i²``, d_i the depth of q_i in
        the band next to its nearer limit (0 outside the bands): ``∂V/∂q_i = d_i``, signed."""
        model = self.model
        S = model.SRows(q, kind)
        grad = [0.0] * model.num_actuators()
        for i, low, high in self._values.bands:
            x = q[i]
            depth = Select(x > high, x - high, 0.0) + Select(x < low, x - low, 0.0)
            for j, s_ij in enumerate(S[i]):
                if not (isinstance(s_ij, float) and s_ij == 0.0):
                    grad[j] = grad[j] + (depth if isinstance(s_ij, float) and s_ij == 1.0
                                         else s_ij * depth)
        return grad


def _PositionLimits(model, limits):
    """(lower, upper) float arrays of shape (n,), lower <= upper (the law's option)."""
    n = model.num_positions()
    if limits is None:
        raise ValueError(
            "null_space='joint_limits' needs position_limits=(lower, upper) of q (e.g. "
            "robot.position_limits(); TaskSpaceController passes its robot's)")
    try:
        lower, upper = (np.array(v, dtype=float).reshape(-1) for v in limits)
    except (TypeError, ValueError):
        raise ValueError(f"position_limits must be (lower, upper), each {n} numbers (±inf where "
                         f"there is none); got {limits!r}") from None
    if lower.shape != (n,) or upper.shape != (n,) or np.any(np.isnan(lower)) or \
            np.any(np.isnan(upper)) or np.any(lower > upper):
        raise ValueError(
            f"position_limits must be (lower, upper), each {n} numbers with lower <= upper "
            f"(±inf where there is none), for q = {list(model.position_names())}; got "
            f"lower = {lower.tolist()}, upper = {upper.tolist()}")
    lower.flags.writeable = upper.flags.writeable = False
    return lower, upper


def _LimitBands(lower, upper, margin):
    """(i, lower + β range, upper − β range) of every coordinate with two finite limits."""
    bands = []
    for i, (low, high) in enumerate(zip(lower, upper)):
        if np.isfinite(low) and np.isfinite(high) and high > low:
            width = margin * (high - low)
            bands.append((i, float(low + width), float(high - width)))
    return tuple(bands)
