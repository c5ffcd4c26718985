"""The whole-body task-space QP: the analytic law of eqs. 9-11 as the closest command that keeps
the robot's limits, with the nonholonomic constraint exact at the torque level.

At each control step (state q, η; desired r_d, ṙ_d, r̈_d) the controller solves, over the actuator
accelerations η̇ (m), the actuator forces τ (m) and one slack s ≥ 0 per relaxable constraint,

    minimize   ½ w_t ‖B (η̇ − a_law)‖²_W + ½ w_n ‖η̇ − a_law‖² + ½ ε ‖τ − τ_law‖²
               + Σ_groups ρ_g (s + ½ s²)
    subject to M η̇ − Sᵀ E τ = −m                          (eq. 8: the dynamics, never relaxed)
               |τ_j| ≤ effort_j                            (efforts, never relaxed)
               speeds, joint limits, friction, distances   (each row with its slack)

where (a_law, τ_law) is the analytic law's command at the same state and time (eq. 11's
acceleration and eq. 9's torque, :mod:`mm_drake.control.task_space`). The dynamics enter as an
equality in (η̇, τ), so every command the QP gives is one the reduced dynamics realize: the
plant's q̇ = S(q) η holds by construction, and the constraint force λ (affine in (η̇, τ),
:mod:`mm_drake.control.qp_terms`) can be bounded like any other quantity.

**The QP is eqs. 9-11 when nothing binds.** (a_law, τ_law) satisfies the dynamics (eq. 9 is
their solution for η̇ = a_law) and makes every cost term zero, so when no inequality is active
it is the QP's unique minimizer: the QP returns the analytic law's τ (to the solver's round-off;
the tests assert 1e-6 relative and measure ~1e-12 with DAQP).

**Weights, not a strict hierarchy.** When a constraint binds, the command must move away from
the law's; the task term ``w_t ‖B Δη̇‖²`` is the change of the end effector's acceleration
r̈ = B η̇ + Ḃη from the one eq. 10 asks (away from singularities B a_law + Ḃη = r̈_d + K_d ė + K_p e
exactly), and ``w_n ‖Δη̇‖²`` prices every change of the actuators' accelerations, the task's
null space included. With w_n ≪ w_t the QP gives way in the null space first and keeps the
task at almost any cost — which is what a strict hierarchy (task, then posture on its optimal
set, two solves per step) would do, and what goes wrong: when friction holds a TIAGo's base
back, a QP with w_n = 10⁻³ w_t swings the arm out to keep the tool on its path, runs it into
its joint limits and then loses the path by 1.1 m, while with the default w_n = 0.1 w_t the
tool lags by 0.3 m and catches up once the path asks less (both measured in the friction
tests). So: weights, one solve per step, and w_n acting as the damping of how hard the other
actuators compensate for the one that is held back (as λ² does in a damped least-squares
inverse). The task still has ten times the weight, so the posture gives way first.

**Constraints** (each optional, each reported when active, :class:`QpOptions`):

- *efforts*: ``|τ_j| ≤ effort_j``, the description's ``<limit effort>`` (wheel motor torques at
  the wheel level) — never relaxed (a motor cannot give more); for a joint whose weight a
  passive counterbalance carries (``Robot.gravity_compensated_joints``, e.g. PR2's arm) the
  limit bounds the motor's share, ``|τ_j − τ_g,j(q)| ≤ effort_j``, τ_g the holding effort;
- *speeds*: a first-order barrier ``η̇_j ≤ (v_j − η_j)/T`` and ``η̇_j ≥ (−v_j − η_j)/T`` with
  T = max(speed_horizon, period) ≥ the period, so that η_j + h η̇_j stays within ±v_j at the
  next step and approaches its limit with time constant T;
- *joint limits*: a second-order barrier per joint with limits,
  ``q̈_i + k₁ q̇_i + k₂ (q_i − lower_i) ≥ 0`` (and its mirror at the upper limit), with
  q̈ = S η̇ + Ṡη, k₁ = 2ω, k₂ = ω² (ω = joint_barrier_frequency): a joint approaches its limit
  at most critically damped and never crosses it in continuous time; started outside, it is
  brought back at rate ω;
- *friction* (:class:`FrictionBudget`): the wheels' forces inside a pyramid of their friction
  cones, with λ affine in (η̇, τ);
- *distances* (with a scene): ``d̈ + k₁ ḋ + k₂ (d − d_min) ≥ 0`` per robot-obstacle (or chosen
  self-collision) pair within the influence distance, ḋ and d̈ through the witness points'
  Jacobian and S (``mm_drake.scene``).

**Relaxation.** When the constraints cannot all hold (a barrier asks for more than the efforts
give), the slacks relax them in the order of :attr:`QpOptions.relax_order` — by default speeds
first, then friction, then joint limits, then distances — through penalties ρ_g that grow by a
factor :data:`RELAX_STEP` from one group to the next. The penalty is exact (its linear part
exceeds the constraints' multipliers in practice), so a constraint that can hold does. The
dynamics and the efforts never relax, so the QP is always feasible: its solution is never a NaN
and never a silent hold. Every step reports which constraints were active and which relaxed,
and by how much.

Units: SI; slacks in the units of their rows: accelerations (m/s², rad/s²) for speeds, joints
and distances, and forces divided by the robot's mass (m/s²) for friction.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.control.qp_solvers import QP_SOLVERS, MakeQpSolver
from mm_drake.control.qp_terms import QpLayout, QpNumbers, QpProblemFunction
from mm_drake.validation import Boolean, NonNegative, Positive

if TYPE_CHECKING:
    from collections.abc import Callable, Sequence

    import numpy.typing as npt

    from mm_drake.control.task_space import TaskSpaceLaw
    from mm_drake.dynamics.limits import ActuatorLimits
    from mm_drake.dynamics.multibody import MultibodyWorkspace
    from mm_drake.dynamics.reduced import ReducedDynamics
    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.robots.robot import Robot
    from mm_drake.scene import DistanceQuery

__all__ = [
    "CONSTRAINT_GROUPS",
    "CheckDistances",
    "CheckWorldOptions",
    "DEFAULT_CONTROL_PERIOD",
    "FrictionBudget",
    "QpOptions",
    "QpStep",
    "QpWorkspace",
    "RELAX_STEP",
    "STATUS_CODES",
    "TaskSpaceQp",
]

#: The control period [s] of the discrete controllers (1 kHz, as a real robot's torque loop).
DEFAULT_CONTROL_PERIOD = 1e-3
#: The constraint groups, in the order rows are laid out.
CONSTRAINT_GROUPS = ("dynamics", "efforts", "speeds", "joint_limits", "friction", "distances")
#: The groups that relax (through slacks), in the default order: first relaxed first.
RELAXABLE = ("speeds", "friction", "joint_limits", "distances")
#: The penalty of the first group to relax; each next group's is RELAX_STEP times larger.
RELAX_BASE = 1e2
RELAX_STEP = 100.0
#: A step's status, as the number the controller's output carries.
STATUS_CODES = {"solved": 0, "relaxed": 1, "failed": 2}


@dataclass(frozen=True)
class FrictionBudget:
    """The floor's friction as a constraint of the QP.

    Args:
        mu: the Coulomb coefficient between the driven wheels and the floor (> 0).
        normal_load: the normal force on the driven wheels [N]: at the base level one number
            (both wheels together), at the wheel level one per driven wheel; None (default):
            the static share of the robot's weight on them at the current configuration,
            from the description's wheel and caster contact points and the centre of mass.
        safety: the fraction of μ the controller may use (in (0, 1]; default 1).

    At the base level (a differential drive, E = S: τ_v is the base's traction force and λ its
    lateral force) the pyramid ``|τ_v| + |λ_lat| ≤ safety μ N`` bounds the floor's horizontal
    force on the wheels; at the wheel level (λ = (lateral, traction per wheel)) each wheel i
    carries the lateral force in proportion to its load, ``λ_lat N_i / ΣN``, and
    ``|traction_i| + |λ_lat| N_i / ΣN ≤ safety μ N_i``: a pyramid inscribed in each wheel's cone
    (conservative by at most a factor √2 in a diagonal direction)."""

    mu: float
    normal_load: float | tuple | None = None
    safety: float = 1.0

    def __post_init__(self):
        Positive("mu", self.mu, owner="FrictionBudget")
        safety = Positive("safety", self.safety, owner="FrictionBudget")
        if safety > 1.0:
            raise ValueError(f"FrictionBudget: safety must be in (0, 1] (the fraction of μ "
                             f"used); got {self.safety!r}")
        if self.normal_load is not None:
            loads = np.atleast_1d(np.asarray(self.normal_load, dtype=float))
            if loads.ndim != 1 or not np.all(np.isfinite(loads)) or np.any(loads <= 0.0):
                raise ValueError(f"FrictionBudget: normal_load must be None or positive finite "
                                 f"newtons (one number, or one per driven wheel); got "
                                 f"{self.normal_load!r}")
            object.__setattr__(self, "normal_load",
                               float(loads[0]) if loads.size == 1 and np.ndim(self.normal_load)
                               == 0 else tuple(loads.tolist()))

    #: The pyramid's faces: the signs of (traction, lateral force), in the order of the rows.
    FACES = ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0))

    @staticmethod
    def Mode(model: MobileManipulatorModel) -> str:
        """``"wheels"`` (a wheel-level differential drive: λ = (lateral, traction left,
        traction right)) or ``"base"`` (a base-level one: λ its lateral force, τ_v its
        traction) for ``model``; any other base is refused (ValueError)."""
        from mm_drake.kinematics.wheel_base import DifferentialDriveWheelBase

        k = model.num_constraints()
        if isinstance(model.base, DifferentialDriveWheelBase):
            if k != 3:
                raise ValueError("a wheel-level friction budget needs λ = (lateral, traction "
                                 f"left, traction right); the model has {k} constraints")
            return "wheels"
        if k != 1 or "lateral" not in model.constraint_names()[0]:
            raise ValueError(f"a base-level friction budget needs a differential drive's one "
                             f"lateral constraint; {model.name!r} has {k} constraints "
                             f"{list(model.constraint_names())}")
        if model.actuator_velocity_names()[0] != "v":
            raise ValueError("a base-level friction budget reads the base's traction force as "
                             "the first actuator's τ (a differential drive's v with E = S)")
        return "base"

    def Pyramid(self, mode: str, loads: npt.ArrayLike, num_actuators: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The pyramid as rows ``G_λ λ + G_τ τ <= b`` (see the class docstring), for the normal
        ``loads`` [N] (base level: their sum counts; wheel level: one per driven wheel):
        (G_λ (rows × k), G_τ (rows × m), b (rows)), rows in the order of :attr:`FACES` (per
        wheel at the wheel level). Written on the loads' own scalars (float, or AutoDiffXd
        for a planner's derivatives with respect to q), so the QP controller and the planner
        keep one pyramid."""
        loads = np.atleast_1d(np.asarray(loads))
        mu = self.mu * self.safety
        zero = 0.0 * loads[0]
        rows_lambda, rows_tau, bounds = [], [], []
        if mode == "base":
            total = np.sum(loads)
            for st, sl in self.FACES:
                rows_lambda.append([sl + zero])
                rows_tau.append([st + zero] + [zero] * (num_actuators - 1))
                bounds.append(mu * total)
        elif mode == "wheels":
            if loads.size != 2:
                raise ValueError(f"the wheel-level friction budget needs one normal load per "
                                 f"driven wheel (2); got {loads.tolist()}")
            total = loads[0] + loads[1]
            for wheel in range(2):
                share = loads[wheel] / total
                for st, sl in self.FACES:
                    row = [sl * share, zero, zero]
                    row[1 + wheel] = st + zero
                    rows_lambda.append(row)
                    rows_tau.append([zero] * num_actuators)
                    bounds.append(mu * loads[wheel])
        else:
            raise ValueError(f"mode must be 'base' or 'wheels'; got {mode!r}")
        return np.array(rows_lambda), np.array(rows_tau), np.array(bounds)


def CheckWorldOptions(options: object, owner: str) -> None:
    """The checks the QP's and the planner's options share, on a frozen dataclass ``options``
    (``QpOptions``, ``PlanOptions``): ``efforts``, ``speeds``, ``joint_limits`` and
    ``distances`` each True or False; ``friction`` None, a :class:`FrictionBudget` or a table
    of its fields (then replaced by the budget it describes); ``minimum_distance`` > 0 [m] and
    ``influence_distance`` > it [m]. A ValueError names ``owner``, the field and the value."""
    for name in ("efforts", "speeds", "joint_limits", "distances"):
        object.__setattr__(options, name, Boolean(name, getattr(options, name), owner=owner))
    friction = options.friction
    if isinstance(friction, dict):
        friction = FrictionBudget(**friction)
        object.__setattr__(options, "friction", friction)
    if friction is not None and not isinstance(friction, FrictionBudget):
        raise ValueError(f"{owner}: friction must be None or a FrictionBudget; got "
                         f"{friction!r}")
    CheckDistances(options.minimum_distance, options.influence_distance, owner)


def CheckDistances(minimum_distance: float, influence_distance: float, owner: str) -> None:
    """``minimum_distance`` > 0 [m] and ``influence_distance`` > it [m] (the distance rows'
    pair, in the QP's, the planner's and the MPC's options); a ValueError names ``owner``."""
    Positive("minimum_distance", minimum_distance, "m", owner=owner)
    Positive("influence_distance", influence_distance, "m", owner=owner)
    if influence_distance <= minimum_distance:
        raise ValueError(f"{owner}: influence_distance ({influence_distance!r} m) "
                         f"must exceed minimum_distance ({minimum_distance!r} m)")


@dataclass(frozen=True)
class QpOptions:
    """The options of the whole-body QP controller (one frozen value; :meth:`AsDict` /
    :meth:`FromDict` for scenario files). See the module docstring for each constraint.

    Attributes:
        period: the control period h [s] (the controller holds τ between updates).
        efforts, speeds, joint_limits: keep the description's effort, speed and joint-position
            limits.
        friction: None, or a :class:`FrictionBudget`.
        distances: keep the scene's minimum distance (only with a scene).
        minimum_distance: d_min [m] between the robot's collision geometry and obstacles.
        influence_distance: pairs farther than this [m] are not constrained.
        max_distance_pairs: the most pairs constrained per step (the closest).
        self_collision_pairs: link-name pairs whose distance is kept too.
        joint_limit_margin: the barrier keeps each joint this far [m or rad] inside its limits
            (default 1e-4: τ is held over a period, so the state moves within it as the
            barrier did not plan; measured overshoot ~1e-7, which the margin absorbs).
        speed_margin: the speed barrier keeps each actuator this fraction below its speed
            limit (default 1e-4, for the same reason: measured ~5e-7).
        joint_barrier_frequency: ω [rad/s] of the joint-limit barrier (k₁ = 2ω, k₂ = ω²).
        distance_barrier_frequency: ω [rad/s] of the distance barrier.
        speed_horizon: T [s] of the speed barrier (at least the period).
        task_weight: w_t (a number, or one per task coordinate).
        posture_weight: w_n, relative to w_t (default 0.1; see the module docstring).
        relax_order: the relaxable groups, first relaxed first.
        solver: one of ``"daqp"`` (default), ``"osqp"``, ``"clarabel"``.
    """

    period: float = DEFAULT_CONTROL_PERIOD
    efforts: bool = True
    speeds: bool = True
    joint_limits: bool = True
    friction: FrictionBudget | None = None
    distances: bool = True
    minimum_distance: float = 0.05
    influence_distance: float = 0.3
    max_distance_pairs: int = 8
    self_collision_pairs: tuple = ()
    joint_limit_margin: float = 1e-4
    speed_margin: float = 1e-4
    joint_barrier_frequency: float = 10.0
    distance_barrier_frequency: float = 10.0
    speed_horizon: float = 0.05
    task_weight: float | tuple = 1.0
    posture_weight: float = 0.1
    relax_order: tuple = RELAXABLE
    solver: str = "daqp"

    def __post_init__(self):
        owner = "QpOptions"
        Positive("period", self.period, "s", owner=owner)
        CheckWorldOptions(self, owner)
        if (isinstance(self.max_distance_pairs, bool)
                or not isinstance(self.max_distance_pairs, (int, np.integer))
                or self.max_distance_pairs < 1):
            raise ValueError(f"{owner}: max_distance_pairs must be an integer >= 1; got "
                             f"{self.max_distance_pairs!r}")
        pairs = tuple(tuple(p) for p in self.self_collision_pairs)
        if any(len(p) != 2 or not all(isinstance(x, str) for x in p) for p in pairs):
            raise ValueError(f"{owner}: self_collision_pairs must be pairs of link names; got "
                             f"{self.self_collision_pairs!r}")
        object.__setattr__(self, "self_collision_pairs", pairs)
        NonNegative("joint_limit_margin", self.joint_limit_margin, "m or rad", owner=owner)
        if not 0.0 <= NonNegative("speed_margin", self.speed_margin, owner=owner) < 1.0:
            raise ValueError(f"{owner}: speed_margin must be in [0, 1) (a fraction of each "
                             f"speed limit); got {self.speed_margin!r}")
        Positive("joint_barrier_frequency", self.joint_barrier_frequency, "rad/s", owner=owner)
        Positive("distance_barrier_frequency", self.distance_barrier_frequency, "rad/s",
                 owner=owner)
        Positive("speed_horizon", self.speed_horizon, "s", owner=owner)
        weights = np.atleast_1d(np.asarray(self.task_weight, dtype=float))
        if weights.ndim != 1 or not np.all(np.isfinite(weights)) or np.any(weights <= 0.0):
            raise ValueError(f"{owner}: task_weight must be a positive number or one per task "
                             f"coordinate; got {self.task_weight!r}")
        if np.ndim(self.task_weight) != 0:
            object.__setattr__(self, "task_weight", tuple(weights.tolist()))
        Positive("posture_weight", self.posture_weight, owner=owner)
        order = tuple(self.relax_order)
        if sorted(order) != sorted(RELAXABLE):
            raise ValueError(f"{owner}: relax_order must order the groups {list(RELAXABLE)} "
                             f"(each once); got {self.relax_order!r}")
        object.__setattr__(self, "relax_order", order)
        if self.solver not in QP_SOLVERS:
            raise ValueError(f"{owner}: solver must be one of {list(QP_SOLVERS)}; got "
                             f"{self.solver!r}")

    def AsDict(self) -> dict:
        """Plain data (for a scenario file)."""
        data = asdict(self)
        data["self_collision_pairs"] = [list(p) for p in self.self_collision_pairs]
        data["relax_order"] = list(self.relax_order)
        return data

    @classmethod
    def FromDict(cls, data: dict, where: str = "qp options") -> QpOptions:
        """The options a mapping names (unknown keys refused, listing the valid ones)."""
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected a table of QP options; got {data!r}")
        valid = [f.name for f in fields(cls)]
        unknown = sorted(set(data) - set(valid))
        if unknown:
            raise ValueError(f"{where}: unknown QP option(s) {unknown}; the options are {valid}")
        try:
            return cls(**data)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{where}: {err}") from None

    def RelaxPenalty(self, group: str) -> float:
        """ρ of a relaxable group."""
        return RELAX_BASE * RELAX_STEP ** self.relax_order.index(group)


@dataclass
class QpStep:
    """One control step of :class:`TaskSpaceQp`.

    Attributes:
        tau (m): the command; etadot (m): the actuator accelerations it gives (eq. 8).
        tau_law, a_law (m): the analytic law's command at the same state and time.
        status: ``"solved"`` (every constraint holds), ``"relaxed"`` (some slack > 0) or
            ``"failed"`` (the solver failed: τ is then the law's, scaled into the effort
            limits by :func:`mm_drake.control.limits.ScaleToEffortLimits`'s rule; reported).
        active (n_c bools), slack (n_c): per constraint of :attr:`TaskSpaceQp.constraint_names`.
        iterations, solve_time [s]: the solver's.
        posture_error, posture_error_rate (p), manipulability: the law's.
    """

    tau: np.ndarray
    etadot: np.ndarray
    tau_law: np.ndarray
    a_law: np.ndarray
    status: str
    active: np.ndarray
    slack: np.ndarray
    iterations: int
    solve_time: float
    posture_error: np.ndarray
    posture_error_rate: np.ndarray
    manipulability: float
    distance_names: tuple = field(default_factory=tuple)
    distances: np.ndarray = field(default_factory=lambda: np.zeros(0))


class TaskSpaceQp:
    """The whole-body QP of one robot (see the module docstring).

    Args:
        robot: the ``Robot``.
        law: the analytic law (``TaskSpaceLaw``; it gives a_law, and its gains define eq. 10's
            target), on ``ControlModel(robot.model)``.
        dynamics: the controller's ``ReducedDynamics`` (float).
        options: :class:`QpOptions`.
        actuator_limits: the ``ActuatorLimits`` whose efforts and speeds are kept (None: none).
        position_limits: (lower, upper) of q (n each; ±inf where none), the joint limits kept
            (the base's planar pose x, y, φ is never limited).
        distance_query: a callable returning a new ``mm_drake.scene.DistanceQuery`` (one per
            workspace: a query holds its own plant context), or None: no distance constraints.
        normal_loads: for a friction budget without ``normal_load``: a callable
            ``(workspace, q) -> loads`` (one per driven wheel; default
            ``mm_drake.robots.loads.WheelLoads(robot)``, the static share of the weight).

    :meth:`Solve` is the step; :attr:`constraint_names` name the entries of its reports.

    The variables are η̇ (m) and the slacks: τ is eq. 9 at the QP's η̇, ``τ = T η̇ + t0``
    (:mod:`mm_drake.control.qp_terms`), so the dynamics M η̇ + m = Sᵀ E τ hold to round-off
    whatever the solver's tolerance, and the problem's conditioning does not depend on the
    actuators' force scales (a 2000 N torso next to a 3 N m wrist).
    """

    def __init__(self, robot: Robot, law: TaskSpaceLaw, dynamics: ReducedDynamics,
                 options: QpOptions, *, actuator_limits: ActuatorLimits | None = None,
                 position_limits: tuple | None = None,
                 distance_query: Callable[[], DistanceQuery] | None = None,
                 normal_loads: Callable[..., np.ndarray] | None = None) -> None:
        if not isinstance(options, QpOptions):
            raise ValueError(f"options must be QpOptions; got {options!r}")
        model = robot.model
        self.robot, self.law, self.dynamics, self.options = robot, law, dynamics, options
        self.model = model
        n, m, p = model.num_positions(), model.num_actuators(), model.num_task_coordinates()
        self._n, self._m, self._p = n, m, p
        # Actuators whose joint a passive counterbalance carries: the effort limit bounds the
        # motor's share, τ_j minus the joint's holding effort (mm_drake.robots.limits).
        from mm_drake.robots.limits import CompensatedActuators

        self._compensated = np.array(CompensatedActuators(robot), dtype=int)
        self._limits = actuator_limits
        if (options.friction is not None and options.friction.normal_load is None
                and normal_loads is None):
            from mm_drake.robots.loads import WheelLoads

            normal_loads = WheelLoads(robot)
        self._normal_loads = normal_loads
        names = list(model.actuator_velocity_names())
        constraint_names, groups = [], []

        def Add(group, labels):
            constraint_names.extend(f"{group}:{label}" for label in labels)
            groups.extend([group] * len(labels))

        # Efforts: two-sided rows on τ = T η̇ + t0 (hard).
        self._effort = np.full(m, np.inf)
        if options.efforts and actuator_limits is not None:
            self._effort = np.array(actuator_limits.effort, dtype=float)
        self._effort_index = np.flatnonzero(np.isfinite(self._effort))
        Add("effort", [names[j] for j in self._effort_index])
        # Speeds: two rows and one slack per actuator with a finite speed limit.
        self._speed = np.full(m, np.inf)
        if options.speeds and actuator_limits is not None:
            self._speed = np.array(actuator_limits.velocity, dtype=float)
        self._speed_index = np.flatnonzero(np.isfinite(self._speed))
        Add("speed", [names[j] for j in self._speed_index])
        # Joint limits: two rows and one slack per coordinate with a finite limit.
        self._lower = np.full(n, -np.inf)
        self._upper = np.full(n, np.inf)
        if options.joint_limits and position_limits is not None:
            lower, upper = (np.array(v, dtype=float).reshape(-1) for v in position_limits)
            if lower.shape != (n,) or upper.shape != (n,):
                raise ValueError(f"position_limits must be (lower, upper), {n} values each; got "
                                 f"shapes {lower.shape} and {upper.shape}")
            self._lower, self._upper = lower.copy(), upper.copy()
            pose = list(model.base.pose_indices())
            self._lower[pose], self._upper[pose] = -np.inf, np.inf
        margin = options.joint_limit_margin
        self._joint_index = np.flatnonzero(np.isfinite(self._lower) | np.isfinite(self._upper))
        for i in self._joint_index:
            if (np.isfinite(self._lower[i]) and np.isfinite(self._upper[i])
                    and self._upper[i] - self._lower[i] <= 2.0 * margin):
                raise ValueError(f"QpOptions: joint_limit_margin {margin!r} leaves no room "
                                 f"inside the limits of {model.position_names()[i]!r} "
                                 f"[{self._lower[i]}, {self._upper[i]}]")
        Add("joint", [model.position_names()[i] for i in self._joint_index])
        # Friction: one row and one slack per face of each pyramid.
        self._friction = options.friction
        self._friction_rows = self._FrictionLayout(options.friction)
        Add("friction", self._friction_rows)
        # Distances: a fixed number of slots, the closest pairs.
        if distance_query is not None and not callable(distance_query):
            raise ValueError("distance_query must be a callable that makes a DistanceQuery (one "
                             f"per workspace); got {distance_query!r}")
        self._distance_query = distance_query if options.distances else None
        self._slots = options.max_distance_pairs if self._distance_query is not None else 0
        Add("distance", [str(k) for k in range(self._slots)])
        self.constraint_names = tuple(constraint_names)
        self.constraint_groups = tuple(groups)

        # ---- variables [η̇; slacks] and rows ----------------------------------------------
        ne, nv, nj = len(self._effort_index), len(self._speed_index), len(self._joint_index)
        nf, nd = len(self._friction_rows), self._slots
        self._ns = ns = nv + nj + nf + nd
        nx = m + ns
        self._nx = nx
        self._row_effort = 0
        self._row_speed = ne
        self._row_joint = self._row_speed + 2 * nv
        self._row_friction = self._row_joint + 2 * nj
        self._row_dist = self._row_friction + nf
        rows = self._row_dist + nd
        self._col_speed = m
        self._col_joint = m + nv
        self._col_friction = self._col_joint + nj
        self._col_dist = self._col_friction + nf
        A = np.zeros((rows, nx))
        self._lb = np.concatenate([np.full(m, -np.inf), np.zeros(ns)])
        self._ub = np.full(nx, np.inf)
        for k, j in enumerate(self._speed_index):
            r = self._row_speed + 2 * k
            A[r, j] = A[r + 1, j] = 1.0
            A[r, self._col_speed + k], A[r + 1, self._col_speed + k] = 1.0, -1.0
        for k in range(nj):
            r = self._row_joint + 2 * k
            A[r, self._col_joint + k], A[r + 1, self._col_joint + k] = 1.0, -1.0
        for k in range(nf):
            A[self._row_friction + k, self._col_friction + k] = -1.0  # row − s ≤ bound
        for k in range(nd):
            A[self._row_dist + k, self._col_dist + k] = 1.0  # row + s ≥ bound
        # ---- the cost ------------------------------------------------------------------
        if np.ndim(options.task_weight) != 0 and len(options.task_weight) != p:
            raise ValueError(f"QpOptions: task_weight has {len(options.task_weight)} entries "
                             f"for the {p} task coordinates {list(model.task_coordinate_names())}")
        self._task_weight = np.broadcast_to(np.asarray(options.task_weight, dtype=float),
                                            (p,)).copy()
        H, f = np.zeros((nx, nx)), np.zeros(nx)
        penalties = np.concatenate([
            np.full(nv, options.RelaxPenalty("speeds")),
            np.full(nj, options.RelaxPenalty("joint_limits")),
            np.full(nf, options.RelaxPenalty("friction")),
            np.full(nd, options.RelaxPenalty("distances"))])
        H[m:, m:] = np.diag(penalties)
        f[m:] = penalties
        # What every workspace starts from (the constant entries of the problem).
        self._template = (A, H, f)
        # The step's data, generated (mm_drake.control.qp_terms.QpProblem), and its run-time
        # numbers.
        self._layout = QpLayout(m, n, p, model.num_constraints(),
                                effort_index=self._effort_index, compensated=self._compensated,
                                speed_index=self._speed_index, joint_index=self._joint_index,
                                friction=bool(self._friction_rows), distances=bool(self._slots))
        jl, ju = self._lower[self._joint_index], self._upper[self._joint_index]
        margin = options.joint_limit_margin
        omega = options.joint_barrier_frequency
        self._params = self._layout.Params(
            posture_weight=options.posture_weight, task_weight=self._task_weight,
            effort=self._effort[self._effort_index],
            speed=self._speed[self._speed_index] * (1.0 - options.speed_margin),
            speed_horizon=max(options.speed_horizon, options.period), k1=2.0 * omega,
            k2=omega * omega, lower=np.where(np.isfinite(jl), jl + margin, -1e30),
            upper=np.where(np.isfinite(ju), ju - margin, 1e30))
        self._problem = QpProblemFunction(law, dynamics, self._layout,
                                          QpNumbers(self._layout, self._params))
        self._rows_effort = np.arange(self._row_effort, self._row_effort + ne)
        # Each constraint's rows, in the order of constraint_names.
        pairs = np.concatenate([self._row_speed + 2 * np.arange(nv),
                                self._row_joint + 2 * np.arange(nj)])
        singles = np.arange(self._row_friction, self._row_friction + nf + nd)
        self._first_row = np.concatenate([self._rows_effort, pairs, singles]).astype(int)
        self._second_row = np.concatenate([self._rows_effort, pairs + 1, singles]).astype(int)
        self._rows_speed = self._row_speed + 2 * np.arange(nv)
        self._rows_joint = self._row_joint + 2 * np.arange(nj)
        plant = robot.MakeMultibodyDynamics().plant
        self._mass = float(plant.CalcTotalMass(plant.CreateDefaultContext()))

    def CreateWorkspace(self) -> QpWorkspace:
        """A new workspace: the problem's arrays and the solver (its warm start) for one
        evaluation context (the controller keeps one in each Context, a cache entry)."""
        A, H, f = self._template
        rows = A.shape[0]
        solver = MakeQpSolver(self.options.solver, self._nx, rows, np.zeros(rows, dtype=bool))
        solver.lb[:], solver.ub[:] = self._lb, self._ub
        return QpWorkspace(A.copy(), solver.bl, solver.bu, H.copy(), f.copy(), solver,
                           self.CreateWorkspace,
                           None if self._distance_query is None else self._distance_query())

    @property
    def layout(self) -> QpLayout:
        """What the step's generated data holds (``mm_drake.control.qp_terms.QpLayout``)."""
        return self._layout

    @property
    def parameters(self) -> list[float]:
        """The run-time numbers the generated data takes (``QpLayout.Params``)."""
        return list(self._params)

    def ProblemFunction(self) -> Callable[..., tuple]:
        """The float function generated from ``mm_drake.control.qp_terms.QpProblem`` for this
        QP: ``f(workspace, q, eta, r_d, rdot_d, rddot_d)`` -> the flat data (its bound vectors
        the law's parameters and the QP's :attr:`parameters`)."""
        return self._problem

    @property
    def num_variables(self) -> int:
        """η̇ (m) and the slacks."""
        return self._nx

    @property
    def num_rows(self) -> int:
        """The constraint rows (efforts, speeds, joint limits, friction, distances)."""
        return self._template[0].shape[0]

    # ---- layout helpers --------------------------------------------------------------------
    def _FrictionLayout(self, friction):
        if friction is None:
            return ()
        self._friction_mode = friction.Mode(self.model)
        faces = ("++", "+-", "-+", "--")
        if self._friction_mode == "wheels":
            return tuple(f"{wheel}{face}" for wheel in self.model.base.wheel_names
                         for face in faces)
        return tuple(f"base{face}" for face in faces)

    # ---- one step ------------------------------------------------------------------------
    def Solve(self, qp_workspace: QpWorkspace, workspace: MultibodyWorkspace, q: Sequence[float],
              eta: Sequence[float], r_d: Sequence[float], rdot_d: Sequence[float],
              rddot_d: Sequence[float]) -> QpStep:
        """The step at (q, η) for the desired (r_d, ṙ_d, r̈_d): lists of floats (not checked;
        the controller system checks its inputs). ``qp_workspace``: from
        :meth:`CreateWorkspace`; ``workspace``: the dynamics' (a ``MultibodyWorkspace``)."""
        m = self._m
        data = np.array(self._problem(workspace, q, eta, r_d, rdot_d, rddot_d))
        sl = self._layout.slices
        tau_law, a_law = data[sl["tau_law"]], data[sl["a_law"]]
        T, t0 = data[sl["T"]].reshape(m, m), data[sl["t0"]]
        ws = qp_workspace
        A, bl, bu, H, f = ws.A, ws.bl, ws.bu, ws.H, ws.f
        # Cost: w_t ‖B (η̇ − a_law)‖²_W + w_n ‖η̇ − a_law‖².
        H[:m, :m] = data[sl["H"]].reshape(m, m)
        f[:m] = data[sl["f"]]
        # Efforts: the motor's share of τ = T η̇ + t0 within ±effort.
        r = self._rows_effort
        A[r, :m] = T[self._effort_index]
        bl[r], bu[r] = data[sl["effort_lo"]], data[sl["effort_hi"]]
        # Speeds: (−v − η)/T_v ≤ η̇ ≤ (v − η)/T_v.
        r = self._rows_speed
        bl[r], bu[r + 1] = data[sl["speed_lo"]], data[sl["speed_hi"]]
        # Joint limits: q̈ + k₁ q̇ + k₂ (q − lower) ≥ 0 and its mirror, q̈ = S η̇ + Ṡη.
        r = self._rows_joint
        rows = data[sl["joint_rows"]].reshape(-1, m)
        A[r, :m] = rows
        A[r + 1, :m] = rows
        bl[r], bu[r + 1] = data[sl["joint_lo"]], data[sl["joint_hi"]]
        if self._friction_rows:
            self._FrictionRows(ws, workspace, q, data[sl["L"]].reshape(-1, m), data[sl["l0"]],
                               T, t0)
        names, distances = (), np.zeros(0)
        if self._slots:
            names, distances = self._DistanceRows(ws, q, data[sl["qdot"]],
                                                  data[sl["Sdot_eta"]],
                                                  data[sl["S"]].reshape(-1, m))
        solution = ws.solver.Solve(H, f, A)
        p_err, p_rate, w = data[sl["e"]], data[sl["edot"]], data[sl["w"]][0]
        count = len(self.constraint_names)
        if solution.x is None:
            # The law's command scaled into the effort limits (τ(0) = t0 holds the current
            # velocities), as the analytic controller's actuator_limits does; reported.
            from mm_drake.control.limits import ScaleToEffortLimits

            tau, etadot, _ = ScaleToEffortLimits(_Limits(self._effort), t0.tolist(),
                                                 tau_law.tolist(), a_law.tolist())
            return QpStep(np.array(tau, dtype=float), np.array(etadot, dtype=float), tau_law,
                          a_law, "failed", np.zeros(count, bool), np.zeros(count),
                          solution.iterations, solution.solve_time, p_err, p_rate, float(w),
                          names, distances)
        x = solution.x
        etadot = x[:m].copy()
        tau = T @ etadot + t0
        slack = np.zeros(count)
        slack[len(self._effort_index):] = x[m:]
        rows_active = solution.active_rows
        # A constraint is active when either of its rows is (speeds and joints have two).
        active = rows_active[self._first_row] | rows_active[self._second_row]
        relaxed = slack > 1e-9
        status = "relaxed" if relaxed.any() else "solved"
        return QpStep(tau, etadot, tau_law, a_law, status, active | relaxed, slack,
                      solution.iterations, solution.solve_time, p_err, p_rate, float(w),
                      names, distances)

    def _FrictionRows(self, ws, workspace, q, L, l0, T, t0):
        """The pyramid rows of the friction budget (see :class:`FrictionBudget`), in m/s²
        (forces divided by the robot's mass)."""
        A, bu = ws.A, ws.bu
        budget = self._friction
        scale = 1.0 / self._mass
        loads = budget.normal_load
        if loads is None:
            if self._normal_loads is None:
                raise ValueError("FrictionBudget: give normal_load (newtons on the driven "
                                 "wheels), or a robot whose contact points give the static "
                                 "load")
            loads = self._normal_loads(workspace, q)
        # λ = L η̇ + l0 and τ = T η̇ + t0 (affine in η̇), into the pyramid G_λ λ + G_τ τ <= b.
        G_lambda, G_tau, b = budget.Pyramid(self._friction_mode,
                                            np.asarray(loads, dtype=float), self._m)
        rows = slice(self._row_friction, self._row_friction + len(b))
        A[rows, :self._m] = scale * (G_lambda @ L + G_tau @ T)
        bu[rows] = scale * (b - G_lambda @ l0 - G_tau @ t0)

    def _DistanceRows(self, ws, q, qdot, Sd_eta, S):
        """The distance barrier's rows, the closest pairs in the slots."""
        m = self._m
        result = ws.distance_query.Calc(np.asarray(q), np.asarray(qdot))
        A, bl = ws.A, ws.bl
        r0, slots = self._row_dist, self._slots
        A[r0:r0 + slots, :m] = 0.0
        bl[r0:r0 + slots] = -np.inf
        d = np.asarray(result.distance, dtype=float)
        if d.size == 0:
            return (), d
        order = np.argsort(d)[:slots]
        omega = self.options.distance_barrier_frequency
        k1, k2 = 2.0 * omega, omega * omega
        S, Sd, qd = np.array(S), np.asarray(Sd_eta), np.asarray(qdot)
        d_min = self.options.minimum_distance
        for slot, i in enumerate(order):
            Jd = np.asarray(result.Jd[i], dtype=float)
            A[r0 + slot, :m] = Jd @ S
            bl[r0 + slot] = (-float(Jd @ Sd) - float(result.Jd_dot_qdot[i])
                             - k1 * float(Jd @ qd) - k2 * (d[i] - d_min))
        return tuple(result.names[i] for i in order), d[order]


@dataclass
class QpWorkspace:
    """The per-context scratch of a :class:`TaskSpaceQp`: the problem's arrays (A, the row
    bounds bl and bu — views of the solver's —, H, f), the solver with its warm start and the
    distance query (its own plant context)."""

    A: np.ndarray
    bl: np.ndarray
    bu: np.ndarray
    H: np.ndarray
    f: np.ndarray
    solver: object
    factory: object
    distance_query: object = None

    def __copy__(self):
        # Drake copies cache values when it clones a Context: a clone gets fresh scratch.
        return self.factory()

    def __deepcopy__(self, memo):
        return self.factory()


class _Limits:
    """Effort limits in the shape ScaleToEffortLimits reads."""

    def __init__(self, effort):
        self.effort = tuple(float(x) for x in effort)

    def __len__(self):
        return len(self.effort)
