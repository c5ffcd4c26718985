"""The limits of a robot's description, checked around the ideal model: the start, the joints held
fixed, gravity at the start, and every logged sample of a run.

The ideal plant (eq. 8) has no joint-limit forces and the control law (eqs. 9-11) cannot keep a
limit: a joint driven past its ``<limit lower upper>`` goes on, an actuator asked for more than
its ``<limit effort>`` or ``<limit velocity>`` gives it. Nothing in the model stops there, so
:func:`~mm_drake.systems.closed_loop.Simulate` checks, with the functions of this module:

- before the run (:func:`StartProblems`, :func:`HeldJointProblems`): q0 within
  ``robot.position_limits()`` (the base's planar pose x, y, φ is not a joint and has none) and
  each joint held fixed (a locked joint, a joint off the chain welded at 0) within its limits;
  with the controller's actuator limits on, the effort that holds q0 against gravity within
  them (:func:`GravityProblems`: a joint that gravity alone pushes past its effort limit gives
  way from t = 0);
- after the run, from the logged samples (q, η, τ; not from the controller, so a controller
  that keeps its limits is checked like one that does not): :func:`ReportLimits` gives a
  :class:`LimitReport` with, for each coordinate that left its position limits, each actuator
  beyond its effort limit (|τ_j|, less a declared passive compensation) or its velocity limit
  (|η_j|), the first logged time outside and the largest excess; and the support margins of
  :mod:`mm_drake.robots.support` (the centre of mass and the zero-moment point against the
  wheels' and casters' polygon), the first time each went negative.

What is done about a problem is one setting, ``limits`` (``Simulate(..., limits=...)``, a
scenario's ``limits`` field), one of :data:`LIMIT_MODES`:

============  ===========================================  ====================================
mode          a start outside the limits                   a crossing during the run
============  ===========================================  ====================================
``default``   refused: :class:`LimitError` (a ValueError)  :class:`LimitWarning`
``error``     refused: :class:`LimitError`                 :class:`LimitError` after the run
``warn``      accepted with a :class:`LimitWarning`        :class:`LimitWarning`
``ignore``    accepted silently                            silently (still in the report)
============  ===========================================  ====================================

Gravity beyond the controller's effort limits at the start is a warning before the run
(``default``, ``warn``) or a refusal (``error``). Every message names the joint, the value and
the limits, with units. The report is always computed and kept on the result
(``SimulationResult.limits``), whatever the mode.

Passive gravity compensation: a robot may declare joints whose gravity torque a passive
mechanism carries (``Robot.DeclareGravityCompensation``, a robot file's
``gravity_compensated_joints``; PR2's arms are spring-counterbalanced). Such a joint's motor
gives τ_j − τ_g,j(q), with τ_g(q) the effort that holds q at rest against gravity (eq. 9 at
η = 0, η̇ = 0), and that is what its effort limit bounds here. (The controller's own effort
limits, ``actuator_limits=True``, bound the whole τ_j: they do not know the compensation.)

Values within :data:`POSITION_TOLERANCE` of a position limit, and efforts and speeds within a
relative :data:`RELATIVE_TOLERANCE` of theirs, count as at the limit, not beyond it (a value
written at its limit, rounded).
"""

from __future__ import annotations

import json
import math
import warnings
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.kinematics.units import SignalUnits

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.description.tree import UrdfDescription
    from mm_drake.dynamics.limits import ActuatorLimits
    from mm_drake.dynamics.reduced import ReducedDynamics
    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.robots.robot import Robot
    from mm_drake.robots.support import SupportMargins

__all__ = [
    "ActuatorCoordinates",
    "CheckLimitMode",
    "CheckGravityCompensatedJoints",
    "CompensatedActuators",
    "Enforce",
    "GravityProblems",
    "HeldJointProblems",
    "HoldingEfforts",
    "LIMIT_MODES",
    "LimitCrossing",
    "LimitError",
    "LimitReport",
    "LimitWarning",
    "POSITION_TOLERANCE",
    "PassiveEfforts",
    "PositionProblems",
    "RELATIVE_TOLERANCE",
    "ReportLimits",
    "StartProblems",
]

#: What ``limits`` may be (module docstring): what is done about a limit crossed.
LIMIT_MODES = ("default", "error", "warn", "ignore")
#: Within this of a position limit (m or rad) a coordinate is at it, not beyond.
POSITION_TOLERANCE = 1e-9
#: Within this fraction of an effort or velocity limit an actuator is at it, not beyond.
RELATIVE_TOLERANCE = 1e-9

# When a problem is found: before the run (the start state, held joints) or during it.
_START, _BEFORE_RUN, _RUN = "start", "before_run", "run"


class LimitWarning(UserWarning):
    """A limit of the robot's description is crossed, or will be: a start outside the joint
    limits accepted on request, gravity beyond the controller's effort limits at the start, or
    a position, effort, speed or support limit crossed during a run."""


class LimitError(ValueError):
    """A limit of the robot's description refused (module docstring). Attributes:
    ``problems`` (the messages, one per problem), ``report`` (the run's :class:`LimitReport`,
    None for a refusal before the run) and ``result`` (the run's ``SimulationResult``, None
    before the run)."""

    def __init__(self, message: str, *, problems: Sequence[str] = (),
                 report: LimitReport | None = None, result: object = None) -> None:
        super().__init__(message)
        self.problems = tuple(problems)
        self.report = report
        self.result = result


def CheckLimitMode(mode: object, owner: str = "") -> str:
    """``mode`` if it is one of :data:`LIMIT_MODES`, else a ValueError naming it."""
    if not isinstance(mode, str) or mode not in LIMIT_MODES:
        prefix = f"{owner}: " if owner else ""
        raise ValueError(f"{prefix}limits must be one of {list(LIMIT_MODES)} (what is done about "
                         f"a limit of the robot's description crossed); got {mode!r}")
    return mode


def Enforce(problems: Sequence[str], mode: str, when: str, *, report: LimitReport | None = None,
            result: object = None, stacklevel: int = 3) -> None:
    """Does what ``mode`` says about ``problems`` found ``when`` (``"start"``: the start state or
    a held joint; ``"before_run"``: gravity at the start; ``"run"``: crossings during the run):
    raise :class:`LimitError`, warn with :class:`LimitWarning`, or nothing (module
    docstring's table). No problems: nothing."""
    CheckLimitMode(mode)
    if when not in (_START, _BEFORE_RUN, _RUN):
        raise ValueError(f"when must be one of {[_START, _BEFORE_RUN, _RUN]}; got {when!r}")
    if not problems or mode == "ignore":
        return
    refuse = mode == "error" or (mode == "default" and when == _START)
    head = {_START: "outside the limits of the robot's description at the start",
            _BEFORE_RUN: "beyond the controller's effort limits before the run",
            _RUN: "limits of the robot's description crossed during the run (the ideal model "
                  "enforces none of them)"}[when]
    hint = {_START: "pass limits='warn' to run from there anyway",
            _BEFORE_RUN: "pass limits='warn' or 'ignore' to run anyway",
            _RUN: "the error's result and report hold the run"}[when]
    lines = "; ".join(problems)
    if refuse:
        raise LimitError(f"{head}: {lines} ({hint})", problems=problems, report=report,
                         result=result)
    warnings.warn(f"{head}: {lines}", LimitWarning, stacklevel=stacklevel)


def _Number(x: float, unit: str = "") -> str:
    text = f"{x:.6g}"
    return f"{text} {unit}" if unit and unit != "-" else text


def _Interval(lower: float, upper: float, unit: str) -> str:
    text = f"[{lower:.6g}, {upper:.6g}]"
    return f"{text} {unit}" if unit and unit != "-" else text


# ---- the start ---------------------------------------------------------------------------------
def PositionProblems(q: npt.ArrayLike, lower: npt.ArrayLike, upper: npt.ArrayLike,
                     names: Sequence[str], units: Sequence[str], *, what: str = "q0",
                     skip: Iterable[int] = ()) -> list[str]:
    """One message per coordinate of ``q`` outside [lower, upper] (by more than
    :data:`POSITION_TOLERANCE`), naming it, its value and its limits; coordinates in ``skip``
    (indices, e.g. the base's planar pose) are not checked."""
    q, lower, upper = (np.asarray(v, dtype=float).ravel() for v in (q, lower, upper))
    skip = set(skip)
    problems = []
    for i, value in enumerate(q):
        if i in skip:
            continue
        below, above = lower[i] - value, value - upper[i]
        if below > POSITION_TOLERANCE or above > POSITION_TOLERANCE:
            side = (f"{_Number(below, units[i])} below the lower" if below > 0 else
                    f"{_Number(above, units[i])} above the upper")
            problems.append(f"{what}: {names[i]} = {_Number(value, units[i])} is outside its "
                            f"limits {_Interval(lower[i], upper[i], units[i])} ({side})")
    return problems


def HeldJointProblems(description: UrdfDescription, values: Mapping[str, float | None], *,
                      what: str = "locked joint") -> list[str]:
    """One message per joint of ``values`` (joint name → the value it is held at: a locked
    joint, or a joint welded off the chain; None: a floating or planar joint welded at its
    origin, not checked) outside the ``<limit lower upper>`` of ``description``'s joint.
    Joints without position limits (continuous, or no ``<limit>``) are not checked.

    Raises:
        ValueError: a name that is no joint of the description.
    """
    problems = []
    for name, value in values.items():
        joint = description.joints.get(name)
        if joint is None:
            raise ValueError(f"{what} {name!r} is not a joint of {description.path.name}")
        limits = joint.limits
        if value is None or joint.type == "continuous" or limits is None:
            continue
        lower = -math.inf if limits.lower is None else float(limits.lower)
        upper = math.inf if limits.upper is None else float(limits.upper)
        unit = "m" if joint.type == "prismatic" else "rad"
        problems += PositionProblems([value], [lower], [upper], [repr(name)], [unit],
                                     what=what)
    return problems


def StartProblems(robot: Robot, q0: npt.ArrayLike, *, what: str = "q0") -> list[str]:
    """Every way the start ``q0`` is outside the robot's description: each coordinate of q0
    outside ``robot.position_limits()`` (not the base's planar pose), and each joint the robot
    holds fixed (``UrdfRobot.welded_joints``: locked joints and joints welded off the chain)
    outside its own limits."""
    model = robot.model
    lower, upper = robot.position_limits()
    units = SignalUnits(model)["q"]
    problems = PositionProblems(q0, lower, upper, model.position_names(), units, what=what,
                                skip=model.base.pose_indices())
    held = dict(getattr(robot, "welded_joints", None) or {})
    locked = {name: held.pop(name, value)
              for name, value in (getattr(robot, "locked_joints", None) or {}).items()}
    if locked:
        problems += HeldJointProblems(robot.Description(), locked, what="locked joint")
    if held:
        problems += HeldJointProblems(
            robot.Description(), held,
            what="joint welded off the chain (at 0, or following the joint it mimics; lock "
                 "joints inside their limits with locked_joints)")
    return problems


# ---- actuators and gravity -----------------------------------------------------------------
def ActuatorCoordinates(model: MobileManipulatorModel) -> tuple[int | None, ...]:
    """For each actuator j (entry of η and τ), the coordinate i of q whose rate it is (the row
    of S(q) that is the unit row e_j, at two generic configurations: a wheel or an arm joint),
    or None (a base-level drive's v: the rate of no single coordinate)."""
    n, m = model.num_positions(), model.num_actuators()
    samples = [np.full(n, 0.3), np.linspace(-2.0, 2.0, n)]
    S = [np.asarray(model.CalcS(q), dtype=float) for q in samples]
    result = []
    for j in range(m):
        unit = np.zeros(m)
        unit[j] = 1.0
        rows = [i for i in range(n) if all(np.array_equal(Si[i], unit) for Si in S)]
        result.append(rows[0] if len(rows) == 1 else None)
    return tuple(result)


def _JointNames(robot: Robot) -> tuple[str, ...]:
    """For each coordinate of q, the description's name of it (the URDF joint's; the model's
    name for a coordinate the description does not have, e.g. a car-like base's steering)."""
    names = robot.model.position_names()
    plant = robot.plant_coordinates or ()
    return tuple(plant[i] if i < len(plant) else name for i, name in enumerate(names))


def _ActuatorLabels(robot: Robot) -> tuple[str, ...]:
    """For each actuator, its joint's name in the description, or its η name."""
    joints = _JointNames(robot)
    return tuple(joints[i] if i is not None else name for i, name in zip(
        ActuatorCoordinates(robot.model), robot.model.actuator_velocity_names()))


def CheckGravityCompensatedJoints(robot: Robot, joints: Iterable[str]) -> tuple[str, ...]:
    """``joints`` as a tuple of the description's joint names, each checked to be a joint of
    the robot's q that one actuator drives (its η_j is the joint's rate). Names may be the
    description's (URDF) names or the model's coordinate names.

    Raises:
        ValueError: naming a joint that is not one (with the actuated joints).
    """
    if isinstance(joints, str):
        joints = [joints]
    model = robot.model
    description_names = _JointNames(robot)
    model_names = model.position_names()
    pose = set(model.base.pose_indices())  # the base's planar pose is no joint
    actuated = {i for i in ActuatorCoordinates(model) if i is not None and i not in pose}
    allowed = [description_names[i] for i in sorted(actuated)]
    checked = []
    for joint in joints:
        if not isinstance(joint, str):
            raise ValueError(f"gravity compensation: a joint's name (a string) is expected; "
                             f"got {joint!r}")
        index = (description_names.index(joint) if joint in description_names else
                 model_names.index(joint) if joint in model_names else None)
        if index is None or index not in actuated:
            raise ValueError(f"gravity compensation of {joint!r}: not a joint of "
                             f"{robot.name!r} that an actuator drives; those are {allowed}")
        if description_names[index] not in checked:
            checked.append(description_names[index])
    return tuple(checked)


def HoldingEfforts(dynamics: ReducedDynamics, q: npt.ArrayLike) -> np.ndarray:
    """τ_g(q) (m,): the actuator efforts that hold the configuration q at rest against gravity
    (eq. 9 at η = 0, η̇ = 0: (Sᵀ E)⁻¹ Sᵀ g(q)), in the units of τ."""
    m = dynamics.num_actuators()
    return np.asarray(dynamics.CalcInverseDynamicsTorque(q, np.zeros(m), np.zeros(m)),
                      dtype=float)


def CompensatedActuators(robot: Robot) -> list[int]:
    """The actuators (indices of τ) whose joint a declared passive gravity compensation
    carries (``Robot.gravity_compensated_joints``)."""
    joints = set(getattr(robot, "gravity_compensated_joints", ()))
    if not joints:
        return []
    names = _JointNames(robot)
    return [j for j, i in enumerate(ActuatorCoordinates(robot.model))
            if i is not None and names[i] in joints]


def PassiveEfforts(robot: Robot, dynamics: ReducedDynamics, Q: npt.ArrayLike) -> np.ndarray:
    """(N, m): at each configuration (row of ``Q``), the effort a declared passive gravity
    compensation gives each actuator (its holding effort τ_g,j(q) for a compensated joint, 0
    for the others): what the actuator's motor does not have to give."""
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    passive = np.zeros((Q.shape[0], robot.model.num_actuators()))
    compensated = CompensatedActuators(robot)
    if compensated:
        for k, q in enumerate(Q):
            passive[k, compensated] = HoldingEfforts(dynamics, q)[compensated]
    return passive


def GravityProblems(robot: Robot, q0: npt.ArrayLike, limits: ActuatorLimits,
                    dynamics: ReducedDynamics | None = None, *, what: str = "q0") -> list[str]:
    """One message per actuator whose holding effort against gravity at ``q0``
    (:func:`HoldingEfforts`) exceeds its effort limit in ``limits`` (the controller's, which
    clamp the whole τ_j): such a joint cannot hold the start posture and gives way from
    t = 0. E.g. "r_shoulder_lift_joint needs 52.1 N m against gravity at q0; its effort
    limit is 30 N m". ``dynamics``: default ``robot.MakeDynamics()``."""
    dynamics = dynamics or robot.MakeDynamics()
    tau_g = HoldingEfforts(dynamics, q0)
    units = SignalUnits(robot.model)["tau"]
    labels = _ActuatorLabels(robot)
    compensated = set(CompensatedActuators(robot))
    problems = []
    for j, (need, limit) in enumerate(zip(tau_g, limits.effort)):
        if abs(need) <= limit * (1.0 + RELATIVE_TOLERANCE):
            continue
        note = (" (its declared gravity compensation does not count here: the controller's "
                "effort limits bound the whole τ)" if j in compensated else "")
        problems.append(
            f"{labels[j]} needs {_Number(abs(need), units[j])} against gravity at {what}; its "
            f"effort limit is {_Number(limit, units[j])}: held within it by the controller's "
            f"actuator limits, it gives way from t = 0{note}")
    return problems


# ---- the report of a run ----------------------------------------------------------------------
@dataclass(frozen=True)
class LimitCrossing:
    """One signal that left its limits during a run (from the logged samples).

    Attributes:
        kind: ``"position"`` (q), ``"velocity"`` (η), ``"effort"`` (τ, less a passive
            compensation), ``"center_of_mass"`` or ``"zero_moment_point"`` (the support
            margin, :mod:`mm_drake.robots.support`, whose limit is 0).
        name: the coordinate's name (as in ``SimulationResult.names``: q's, η's, or the
            support signal's).
        joint: the description's joint it belongs to (None if none, e.g. a support margin).
        unit: the unit of the values and excesses.
        lower, upper: the limits (±inf for none).
        first_time: the first logged time [s] at which the signal was beyond its limits (the
            crossing happened after the sample before it).
        first_value: the value then.
        largest_excess: the largest distance beyond the limits over the run (> 0).
        largest_excess_time: when [s].
    """

    kind: str
    name: str
    joint: str | None
    unit: str
    lower: float
    upper: float
    first_time: float
    first_value: float
    largest_excess: float
    largest_excess_time: float

    def Describe(self) -> str:
        """One line: what left which limits, when, and by how much at most."""
        who = self.joint if self.joint is not None else self.name
        what = {"position": f"{who} left its position limits",
                "velocity": f"{who}'s speed went beyond its velocity limit",
                "effort": f"{who}'s effort went beyond its effort limit",
                "center_of_mass": "the centre of mass left the support polygon",
                "zero_moment_point": "the zero-moment point left the support polygon",
                }.get(self.kind, f"{who} crossed a {self.kind} limit")
        if self.kind in ("velocity", "effort"):
            limits = f"|{self.name}| <= {_Number(self.upper, self.unit)}"
        elif self.kind in ("center_of_mass", "zero_moment_point"):
            limits = "margin >= 0"
        else:
            limits = _Interval(self.lower, self.upper, self.unit)
        return (f"{what} ({limits}) at t = {self.first_time:.6g} s (value "
                f"{_Number(self.first_value, self.unit)}); largest excess "
                f"{_Number(self.largest_excess, self.unit)} at t = "
                f"{self.largest_excess_time:.6g} s")

    def AsDict(self) -> dict:
        """JSON-ready (no infinities: an absent limit is None)."""
        def Finite(x):
            return float(x) if math.isfinite(x) else None

        return {"kind": self.kind, "name": self.name, "joint": self.joint, "unit": self.unit,
                "lower": Finite(self.lower), "upper": Finite(self.upper),
                "first_time": self.first_time, "first_value": self.first_value,
                "largest_excess": self.largest_excess,
                "largest_excess_time": self.largest_excess_time}


@dataclass(frozen=True)
class LimitReport:
    """What a run did against the limits of the robot's description (:func:`ReportLimits`).

    Attributes:
        crossings: every :class:`LimitCrossing`, by first time.
        checked: kind → the names checked (the coordinates and actuators with a finite limit).
        gravity_compensated: the actuators whose effort was taken less their passive
            compensation.
        start: the problems found before the run and accepted (``limits="warn"`` or
            ``"ignore"``; gravity at the start), as their messages.
        support: the support margins over the run (a ``SupportMargins``), or None.
        support_note: why there are none (e.g. a robot that gives no support polygon).
        samples: the number of logged samples checked.
    """

    crossings: tuple = ()
    checked: dict = field(default_factory=dict)
    gravity_compensated: tuple = ()
    start: tuple = ()
    support: SupportMargins | None = None
    support_note: str | None = None
    samples: int = 0

    @property
    def crossed(self) -> bool:
        """Whether any limit was crossed during the run."""
        return bool(self.crossings)

    def First(self) -> LimitCrossing | None:
        """The earliest crossing, or None."""
        return self.crossings[0] if self.crossings else None

    def Of(self, kind: str) -> list[LimitCrossing]:
        """The crossings of one kind (``"position"``, ``"velocity"``, ``"effort"``,
        ``"center_of_mass"``, ``"zero_moment_point"``)."""
        return [c for c in self.crossings if c.kind == kind]

    def Find(self, kind: str, name: str) -> LimitCrossing | None:
        """The crossing of ``kind`` by the coordinate ``name`` (or by its joint), or None."""
        for c in self.crossings:
            if c.kind == kind and name in (c.name, c.joint):
                return c
        return None

    def Describe(self) -> list[str]:
        """One line per crossing."""
        return [c.Describe() for c in self.crossings]

    def AsDict(self) -> dict:
        """JSON-ready: the crossings, what was checked, the start's problems and the support
        margins' summary."""
        return {"crossed": self.crossed,
                "crossings": [c.AsDict() for c in self.crossings],
                "checked": {k: list(v) for k, v in self.checked.items()},
                "gravity_compensated": list(self.gravity_compensated),
                "start": list(self.start),
                "support": None if self.support is None else self.support.Summary(),
                "support_note": self.support_note,
                "samples": self.samples,
                "tolerances": {"position": POSITION_TOLERANCE, "relative": RELATIVE_TOLERANCE}}

    def ToJson(self) -> str:
        """:meth:`AsDict` as strict JSON text."""
        return json.dumps(self.AsDict(), allow_nan=False)


def _Crossings(kind, names, joints, units, times, values, lower, upper, tolerance):
    """The crossings of the columns of ``values`` (N, k) beyond [lower, upper] (k,) by more
    than ``tolerance`` (k,), and the names of the columns with a finite limit."""
    values = np.asarray(values, dtype=float)
    crossings, checked = [], []
    for c in range(values.shape[1]):
        if not (math.isfinite(lower[c]) or math.isfinite(upper[c])):
            continue
        checked.append(names[c])
        excess = np.maximum(values[:, c] - upper[c], lower[c] - values[:, c])
        outside = excess > tolerance[c]
        if not outside.any():
            continue
        first = int(np.argmax(outside))
        worst = int(np.argmax(excess))
        crossings.append(LimitCrossing(
            kind=kind, name=names[c], joint=joints[c], unit=units[c], lower=float(lower[c]),
            upper=float(upper[c]), first_time=float(times[first]),
            first_value=float(values[first, c]), largest_excess=float(excess[worst]),
            largest_excess_time=float(times[worst])))
    return crossings, checked


def ReportLimits(robot: Robot, times: npt.ArrayLike, q: npt.ArrayLike, eta: npt.ArrayLike,
                 tau: npt.ArrayLike, *, dynamics: ReducedDynamics | None = None,
                 support: SupportMargins | None = None, support_note: str | None = None,
                 start: Sequence[str] = ()) -> LimitReport:
    """The :class:`LimitReport` of a logged run: ``times`` (N,), ``q`` (N, n), ``eta`` and
    ``tau`` (N, m) against the robot's description: ``robot.position_limits()`` (every
    coordinate but the base's planar pose), ``robot.ActuatorLimits()`` (|η_j| against the
    velocity limits; |τ_j − τ_passive,j(q)| against the effort limits, τ_passive from a
    declared gravity compensation, :func:`PassiveEfforts` with ``dynamics``, default
    ``robot.MakeDynamics()``). ``support``: the run's support margins
    (``mm_drake.robots.support.CalcSupportMargins``), whose negative stretches are crossings
    too; ``start``: problems accepted before the run, kept in the report."""
    model = robot.model
    times = np.asarray(times, dtype=float).ravel()
    q, eta, tau = (np.atleast_2d(np.asarray(v, dtype=float)) for v in (q, eta, tau))
    count = times.shape[0]
    n, m = model.num_positions(), model.num_actuators()
    for name, array, width in (("q", q, n), ("eta", eta, m), ("tau", tau, m)):
        if array.shape != (count, width):
            raise ValueError(f"ReportLimits: {name} must have shape ({count}, {width}) for "
                             f"{count} times; got {array.shape}")
    units = SignalUnits(model)
    joints = _JointNames(robot)
    lower, upper = robot.position_limits()
    pose = set(model.base.pose_indices())
    lower = np.where([i in pose for i in range(n)], -np.inf, lower)
    upper = np.where([i in pose for i in range(n)], np.inf, upper)
    crossings, checked_q = _Crossings(
        "position", model.position_names(), joints, units["q"], times, q, lower,
        upper, np.full(n, POSITION_TOLERANCE))
    limits = robot.ActuatorLimits()
    coordinates = ActuatorCoordinates(model)
    actuator_joints = [joints[i] if i is not None else None for i in coordinates]
    names = model.actuator_velocity_names()
    velocity = np.array(limits.velocity)
    more, checked_eta = _Crossings("velocity", names, actuator_joints, units["eta"], times, eta,
                                   -velocity, velocity, RELATIVE_TOLERANCE * velocity)
    crossings += more
    compensated = CompensatedActuators(robot)
    motor = tau
    if compensated:
        motor = tau - PassiveEfforts(robot, dynamics or robot.MakeDynamics(), q)
    effort = np.array(limits.effort)
    more, checked_tau = _Crossings("effort", names, actuator_joints, units["tau"], times, motor,
                                   -effort, effort, RELATIVE_TOLERANCE * effort)
    crossings += more
    if support is not None:
        crossings += support.Crossings()
    crossings.sort(key=lambda c: (c.first_time, c.kind, c.name))
    return LimitReport(crossings=tuple(crossings),
                       checked={"position": tuple(checked_q), "velocity": tuple(checked_eta),
                                "effort": tuple(checked_tau)},
                       gravity_compensated=tuple(names[j] for j in compensated),
                       start=tuple(start), support=support, support_note=support_note,
                       samples=count)
