"""Model checks against independent references, as a table: check, largest error, tolerance,
pass.

Each check compares one model quantity with something computed another way: Drake's
AutoDiffXd derivatives, central finite differences, Drake's MultibodyPlant on the robot's URDF,
the constrained (Lagrange multiplier) form of the dynamics, energy, the paper robot's closed
form. The same functions back the test suite, the main job and ``mm-drake verify``; the tests
also assert each one directly. Every check takes the robot (or its kinematic model) to check:
none has a default robot.

A check that does not apply to the robot checked (the paper robot's closed form on another
robot, the nonholonomic constraint's checks on a base without one) is a row marked skipped, with
the reason (:attr:`CheckResult.skipped`): it is listed, it does not fail ``verify`` (its
``passed`` is True), and the table's count of checks passed leaves it out (``16 of 16 checks
passed; 5 skipped``). The closed-loop checks run, for each robot, a motion that makes sense for
it: the paper's Figure 2 circle from its Figure 2 start for the paper's robot, and for any other
robot a small move from a start inside its joint limits (:func:`ClosedLoopCheckState`).

Tolerances (why they are what they are):

- ``TOL_EXACT = 1e-12``: two exact formulas evaluated in double precision on quantities of
  size ~1 (lengths < 1 m, |q| < π or a few m) agree to a few hundred ulps (~1e-14); 1e-12
  leaves margin without hiding a wrong term (any modelling error is >= 1e-4 here).
- ``TOL_FD = 1e-8``: central differences with step h = 1e-6 have truncation error
  h²/6 |f'''| ~ 2e-13 and round-off ~ ε |f| / h ~ 2e-10 for |f| ~ 1.
- The simulations (τ = 0 for the energy, the closed loop for eq. 10) run Drake's
  ``runge_kutta5`` (:data:`CHECK_INTEGRATOR`). An error-controlled scheme whose error estimate
  is O(h^p) steps h ~ accuracy^(1/p) / ω, ω the motion's fastest rate: a run costs its duration
  times ω times accuracy^(-1/p). ω is the robot's (an arm folding under gravity whips its light
  distal links; a free-falling torso carries its arm along), accuracy^(-1/p) the scheme's: at
  the accuracies the tolerances below need, p = 5 (Dormand–Prince) instead of 3
  (``runge_kutta3``, Drake's default) lengthens every step ~20 times at 1e-10, on any robot.
  The runs are not stiff (their fastest linearized mode is slower than the longest step they
  take), so an implicit scheme would not lengthen the steps, only add Jacobians.
  ``benchmarks/bench_verify.py`` measures the cost.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np
from pydrake.autodiffutils import AutoDiffXd, ExtractGradient, ExtractValue, InitializeAutoDiff

from mm_drake.control.gains import FreeErrorResponse
from mm_drake.systems.run_metrics import JointLimitMargin

if TYPE_CHECKING:
    import numpy.typing as npt

    from mm_drake.dynamics.reduced import ReducedDynamics
    from mm_drake.kinematics.model import MobileManipulatorModel
    from mm_drake.robots.robot import Robot

__all__ = [
    "CheckResult",
    "SkippedCheck",
    "TOL_EXACT",
    "TOL_FD",
    "CHECK_INTEGRATOR",
    "ENERGY_ACCURACY",
    "ENERGY_TOLERANCE",
    "CLOSED_LOOP_ACCURACY",
    "CLOSED_LOOP_TOLERANCE",
    "SimulateUnforced",
    "RandomConfigurations",
    "AutoDiffJacobian",
    "CheckJacobianAgainstAutoDiff",
    "CheckJacobianAgainstFiniteDifferences",
    "CheckAgainstMultibodyPlant",
    "CheckConstraintAnnihilation",
    "CheckBEqualsJrS",
    "CheckBdotEtaAgainstAutoDiff",
    "CheckSymbolicEndEffectorPosition",
    "CheckCompiledAgainstGeneric",
    "CheckConventionsAgree",
    "RunKinematicChecks",
    "CheckReducedVsConstrained",
    "CheckEnergyRate",
    "CheckEnergyAndConstraintAlongTrajectory",
    "RunDynamicsChecks",
    "AnalyticErrorOfEq10",
    "CheckClosedLoop",
    "CheckClosedLoopAgainstEq10",
    "ClosedLoopCheckState",
    "HasJointLimits",
    "JointLimitMargin",
    "CheckLinearizedEigenvalues",
    "RunClosedLoopChecks",
    "RunChecks",
    "FormatChecks",
]

TOL_EXACT = 1e-12
TOL_FD = 1e-8
_FD_STEP = 1e-6
#: Drake's integration scheme of the checks' simulations (see the module docstring):
#: Dormand–Prince, order 5 with an embedded order-4 error estimate.
CHECK_INTEGRATOR = "runge_kutta5"
#: The unforced run's target accuracy and the energy's tolerance (largest change of KE + V
#: relative to the largest KE along the run). Each step's local error is below ~accuracy
#: (relative) and the drift sums them with both signs: 1e-9 is more than ten times the drift of
#: a correct model on every preset and a thousandth of a Coriolis term's wrong by 1e-6 of itself
#: (tests/test_verification_cost.py).
ENERGY_ACCURACY = 1e-10
ENERGY_TOLERANCE = 1e-9
#: The closed-loop run's target accuracy and the tolerance on its task error against eq. 10's
#: closed form (the error itself is O(0.1) m or rad): a correct model's difference is the
#: scheme's and round-off, orders of magnitude below; a plant 1 % heavier than the controller's
#: model is off by millimetres.
CLOSED_LOOP_ACCURACY = 1e-8
CLOSED_LOOP_TOLERANCE = 1e-9


@dataclass
class CheckResult:
    """One row of the verification table."""

    name: str
    max_error: float
    tolerance: float
    samples: int
    reference: str
    #: "upper": pass if max_error <= tolerance; "lower": the row reports a smallest value
    #: (e.g. a singular value) that must stay >= tolerance.
    bound: str = "upper"
    #: Why the check did not run on this robot (None: it ran). A skipped row does not fail
    #: (``passed`` is True) and has no error (``max_error`` NaN, 0 samples).
    skipped: str | None = None

    @property
    def passed(self) -> bool:
        """True if the check ran and its error is within the tolerance, or it was skipped (it
        does not apply: see :attr:`skipped`)."""
        if self.skipped is not None:
            return True
        if not np.isfinite(self.max_error):
            return False
        if self.bound == "lower":
            return bool(self.max_error >= self.tolerance)
        return bool(self.max_error <= self.tolerance)

    def as_dict(self) -> dict:
        """The row as strict JSON data (``mm_drake.files.JsonReady``: a largest error that is
        not finite, e.g. of a skipped check, is None), with ``passed`` and ``skipped``."""
        from mm_drake.files import JsonReady

        out = asdict(self)
        out["passed"] = self.passed
        return JsonReady(out)


def SkippedCheck(name: str, reason: str, tolerance: float = TOL_EXACT,
                 reference: str = "") -> CheckResult:
    """The row of a check that does not apply to the robot, saying why."""
    return CheckResult(name, float("nan"), tolerance, 0, reference, skipped=reason)


def _Samples(num) -> int:
    """A number of samples, >= 1: a check over no sample cannot fail, so it is refused."""
    if isinstance(num, (bool, np.bool_)) or not isinstance(num, (int, np.integer)) or num < 1:
        raise ValueError(f"the number of samples must be a whole number >= 1 (a check over no "
                         f"sample cannot fail); got {num!r}")
    return int(num)


def RandomConfigurations(model: MobileManipulatorModel, num: int, seed: int = 0) -> np.ndarray:
    """num random q: revolute joints uniform in [-π, π], prismatic in [-2, 2] m (see
    ``MobileManipulatorModel.position_sampling_ranges``)."""
    num = _Samples(num)
    rng = np.random.default_rng(seed)
    high = model.position_sampling_ranges()
    return rng.uniform(-high, high, size=(num, len(high)))


def RandomActuatorVelocities(model: MobileManipulatorModel, num: int,
                             seed: int = 1) -> np.ndarray:
    """num random η, uniform in [-1, 1] (m/s, rad/s)."""
    num = _Samples(num)
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(num, model.num_actuators()))


def _Vee(W):
    return np.array([W[2, 1] - W[1, 2], W[0, 2] - W[2, 0], W[1, 0] - W[0, 1]]) / 2.0


def _JacobianOfPose(X, n):
    """The geometric Jacobian (6 x n) from a pose of AutoDiffXd scalars (derivatives w.r.t. q)."""
    p = X.translation()
    R = X.rotation().matrix()
    Jv = ExtractGradient(p)
    R_val = ExtractValue(R)
    dR = np.array([[r.derivatives() if r.derivatives().size else np.zeros(n) for r in row]
                   for row in R])  # 3 x 3 x n
    Jw = np.column_stack([_Vee(dR[:, :, i] @ R_val.T) for i in range(n)])
    return np.vstack([Jw, Jv])


def AutoDiffJacobian(model: MobileManipulatorModel, q: npt.ArrayLike,
                     frame: int | str = "E") -> np.ndarray:
    """The geometric Jacobian by differentiating FK with AutoDiffXd: translational rows are
    ∂p/∂q; column i of the rotational rows is vee((∂R/∂q_i) Rᵀ)."""
    q_ad = InitializeAutoDiff(np.asarray(q, dtype=float)).reshape(-1)
    return _JacobianOfPose(model.CalcFramePose(q_ad, frame), len(q))


def _CheckedFrames(model):
    """The frames the Jacobian checks cover, {1}…{n} and E, and their indices in
    ``CalcFramePoses`` (one FK evaluation gives every frame's pose)."""
    frames = list(range(1, model.chain.num_joints() + 1)) + ["E"]
    return frames, [model.chain.FrameIndex(frame) for frame in frames]


def CheckJacobianAgainstAutoDiff(model: MobileManipulatorModel, num: int = 200,
                                 seed: int = 0) -> CheckResult:
    """J (geometric method) = AutoDiffXd derivative of FK (:func:`AutoDiffJacobian`), every
    frame {1}…{n} and E."""
    frames, indices = _CheckedFrames(model)
    err = 0.0
    for q in RandomConfigurations(model, num, seed):
        poses = model.CalcFramePoses(InitializeAutoDiff(q).reshape(-1))
        for frame, index in zip(frames, indices):
            err = max(err, np.max(np.abs(model.CalcJacobian(q, frame)
                                         - _JacobianOfPose(poses[index], len(q)))))
    return CheckResult("J = AutoDiffXd d(FK)/dq, all frames", err, TOL_EXACT,
                       num * len(frames), "Drake AutoDiffXd")


def CheckJacobianAgainstFiniteDifferences(model: MobileManipulatorModel, num: int = 100,
                                          seed: int = 2) -> CheckResult:
    """J = central finite differences of FK (translation; rotation via ΔR Rᵀ), all frames."""
    frames, indices = _CheckedFrames(model)
    n = model.num_positions()
    h = _FD_STEP
    err = 0.0
    for q in RandomConfigurations(model, num, seed):
        poses = model.CalcFramePoses(q)
        J = [model.CalcJacobian(q, frame) for frame in frames]
        for i in range(n):
            dq = np.zeros(n)
            dq[i] = h
            plus, minus = model.CalcFramePoses(q + dq), model.CalcFramePoses(q - dq)
            for k, index in enumerate(indices):
                R = poses[index].rotation().matrix()
                Xp, Xm = plus[index], minus[index]
                dp = (Xp.translation() - Xm.translation()) / (2 * h)
                dR = (Xp.rotation().matrix() - Xm.rotation().matrix()) / (2 * h)
                col = np.concatenate([_Vee(dR @ R.T), dp])
                err = max(err, np.max(np.abs(col - J[k][:, i])))
    return CheckResult("J = central finite differences, all frames", err, TOL_FD,
                       num * len(frames), f"central differences, h = {h:g}")


def CheckAgainstMultibodyPlant(robot: Robot, num: int = 200, seed: int = 3) -> list[CheckResult]:
    """X_WE and J of the end effector = Drake's MultibodyPlant on the robot's URDF
    (CalcPoseInWorld / CalcJacobianSpatialVelocity w.r.t. q̇). Returns two results."""
    model = robot.model
    dynamics = robot.MakeMultibodyDynamics()
    err_X = err_J = 0.0
    for q in RandomConfigurations(model, num, seed):
        X = model.CalcEndEffectorPose(q).GetAsMatrix4()
        X_mbp = dynamics.CalcFramePose(q).GetAsMatrix4()
        err_X = max(err_X, np.max(np.abs(X - X_mbp)))
        err_J = max(err_J, np.max(np.abs(model.CalcJacobian(q) - dynamics.CalcFrameJacobian(q))))
    return [
        CheckResult("X_WE = MultibodyPlant (URDF)", err_X, TOL_EXACT, num,
                    "MultibodyPlant.CalcPoseInWorld"),
        CheckResult("J_E = MultibodyPlant (URDF)", err_J, TOL_EXACT, num,
                    "MultibodyPlant.CalcJacobianSpatialVelocity"),
    ]


#: Why the constraint's checks are skipped on a base without one (an omnidirectional base).
_NO_CONSTRAINT = "the base has no nonholonomic constraint (k = 0): A(q) has no column"


def CheckConstraintAnnihilation(model: MobileManipulatorModel, num: int = 500,
                                seed: int = 4) -> list[CheckResult]:
    """Aᵀ S = 0 (eq. 3) and S has full column rank m (smallest singular value reported)."""
    err = 0.0
    sigma_min = np.inf
    for q in RandomConfigurations(model, num, seed):
        A, S = model.CalcA(q), model.CalcS(q)
        if A.size:
            err = max(err, np.max(np.abs(A.T @ S)))
        sigma_min = min(sigma_min, np.linalg.svd(S, compute_uv=False)[-1])
    # Full column rank: the smallest singular value over all samples stays >= 1e-6 (for the
    # paper's S, whose columns are orthonormal, it is 1).
    annihilation = (CheckResult("A^T S = 0 (eq. 3)", err, TOL_EXACT, num, "matrix product")
                    if model.num_constraints() else
                    SkippedCheck("A^T S = 0 (eq. 3)", _NO_CONSTRAINT, TOL_EXACT,
                                 "matrix product"))
    return [
        annihilation,
        CheckResult("S full column rank: min sigma(S) (lower bound)", sigma_min, 1e-6, num,
                    "SVD", bound="lower"),
    ]


def _AutoDiffPostureJacobian(model, q):
    q_ad = InitializeAutoDiff(np.asarray(q, dtype=float)).reshape(-1)
    return ExtractGradient(model.CalcPosture(q_ad))


def CheckBEqualsJrS(model: MobileManipulatorModel, num: int = 200,
                    seed: int = 5) -> CheckResult:
    """B(q) = J_r(q) S(q) (eq. 6), with J_r = AutoDiffXd ∂f/∂q of the posture r = f(q); for a
    task's rotation rows (``"pose_so3"``, whose rates are E's angular velocity) J_r's rows are
    vee((∂R_WE/∂q) R_WEᵀ) by AutoDiffXd (:func:`AutoDiffJacobian`)."""
    err = 0.0
    rows = list(model.task.rotation_rows)
    for q in RandomConfigurations(model, num, seed):
        Jr = _AutoDiffPostureJacobian(model, q)
        if rows:
            Jr[rows] = AutoDiffJacobian(model, q)[:3]
        err = max(err, np.max(np.abs(model.CalcB(q) - Jr @ model.CalcS(q))))
    return CheckResult("B = J_r S, J_r by AutoDiffXd (eq. 6)", err, TOL_EXACT, num,
                       "Drake AutoDiffXd")


def CheckBdotEtaAgainstAutoDiff(model: MobileManipulatorModel, num: int = 200,
                                seed: int = 6) -> CheckResult:
    """Ḃη = (d/dt B(q(t))) η along q̇ = S η, the time derivative taken with AutoDiffXd."""
    err = 0.0
    etas = RandomActuatorVelocities(model, num, seed)
    for q, eta in zip(RandomConfigurations(model, num, seed), etas):
        qdot = model.CalcQdot(q, eta)
        q_ad = np.array([AutoDiffXd(qi, np.array([vi])) for qi, vi in zip(q, qdot)],
                        dtype=object)
        B_ad = model.CalcB(q_ad)
        Bdot = np.array([[b.derivatives()[0] if b.derivatives().size else 0.0 for b in row]
                         for row in B_ad])
        err = max(err, np.max(np.abs(model.CalcBdotTimesEta(q, eta) - Bdot @ eta)))
    return CheckResult("Bdot eta = d/dt B along qdot = S eta", err, TOL_EXACT, num,
                       "Drake AutoDiffXd")


#: The paper robot's coordinates, the closed form's arguments.
PAPER_POSITIONS = ("x", "y", "phi", "theta4", "theta5")


def PaperClosedFormEndEffector(q: npt.ArrayLike) -> np.ndarray:
    """The paper robot's closed form (README, "Readings chosen"): (x_E, y_E, z_E, φ_E)."""
    import math

    x, y, phi, t4, t5 = (float(v) for v in q[:5])  # (a wheel-level q adds the wheel angles)
    return np.array([
        x + 0.150 * math.cos(phi + t4) + 0.168 * math.cos(phi + t4 + t5),
        y + 0.150 * math.sin(phi + t4) + 0.168 * math.sin(phi + t4 + t5),
        0.237,
        phi + t4 + t5,
    ])


def CheckSymbolicEndEffectorPosition(model: MobileManipulatorModel, num: int = 100,
                                     seed: int = 7) -> CheckResult:
    """The symbolic p_WE(q) of the paper's robot equals its closed form: structurally (the
    difference simplifies to 0) and numerically at random q."""
    from pydrake.symbolic import cos, sin

    from mm_drake.analysis.printing import SymbolicModel

    names = tuple(model.position_names()[:5])
    if names != PAPER_POSITIONS:
        raise ValueError(f"CheckSymbolicEndEffectorPosition: the closed form is the paper "
                         f"robot's, q = {PAPER_POSITIONS}; this model's q starts {names} (run "
                         "it on PioneerCyton5Dof().model)")
    terms = SymbolicModel(model)
    x, y, phi, t4, t5 = terms.q[:5]
    closed = [x + 0.150 * cos(phi + t4) + 0.168 * cos(phi + t4 + t5),
              y + 0.150 * sin(phi + t4) + 0.168 * sin(phi + t4 + t5)]
    structural = all((terms.p_WE_W[i] - closed[i]).Expand().EqualTo(0.0) for i in range(2))
    err = 0.0 if structural else np.inf
    for q in RandomConfigurations(model, num, seed):
        env = dict(zip(terms.q, q))
        p = np.array([e.Evaluate(env) for e in terms.p_WE_W])
        err = max(err, np.max(np.abs(p - PaperClosedFormEndEffector(q)[:3])))
    return CheckResult("symbolic p_WE(q) = the paper robot's closed form", err, TOL_EXACT, num,
                       "closed form (structural + numeric)")


def CheckCompiledAgainstGeneric(model: MobileManipulatorModel, num: int = 200,
                                seed: int = 8) -> CheckResult:
    """The generated float (r, B, Ḃη) equals the generic scalar implementation."""
    f = model.TaskKinematicsFunction()
    err = 0.0
    p, m = model.num_task_coordinates(), model.num_actuators()
    etas = RandomActuatorVelocities(model, num, seed)
    for q, eta in zip(RandomConfigurations(model, num, seed), etas):
        r, B, Bde = f(q, eta)
        r0, B0, Bde0 = model.CalcTaskKinematics(q, eta)
        err = max(err, np.max(np.abs(model.WrapPostureError(np.array(r) - r0))),
                  np.max(np.abs(np.reshape(B, (p, m)) - B0)), np.max(np.abs(np.array(Bde) - Bde0)))
    return CheckResult("generated (r, B, Bdot eta) = generic", err, TOL_EXACT, num,
                       "generic scalar code")


def CheckConventionsAgree(model_a: MobileManipulatorModel, model_b: MobileManipulatorModel,
                          num: int = 200, seed: int = 9) -> CheckResult:
    """Two descriptions of one robot (e.g. standard and modified DH) give the same X_WE, J."""
    err = 0.0
    for q in RandomConfigurations(model_a, num, seed):
        err = max(err,
                  np.max(np.abs(model_a.CalcEndEffectorPose(q).GetAsMatrix4()
                                - model_b.CalcEndEffectorPose(q).GetAsMatrix4())),
                  np.max(np.abs(model_a.CalcJacobian(q) - model_b.CalcJacobian(q))))
    return CheckResult(f"{model_a.chain.convention} DH = {model_b.chain.convention} DH (X_WE, J)",
                       err, TOL_EXACT, num, "second DH table")


def RunKinematicChecks(robot: Robot, quick: bool = False) -> list[CheckResult]:
    """Every kinematic check on a robot (its model, and its URDF in MultibodyPlant), and those
    its :class:`~mm_drake.robots.robot.CheckReference` allows: the paper's closed form, a
    second DH description."""
    model = robot.model
    reference = robot.CheckReference()
    scale = 0.25 if quick else 1.0
    n = lambda k: max(10, int(k * scale))  # noqa: E731
    results = [
        CheckJacobianAgainstAutoDiff(model, n(200)),
        CheckJacobianAgainstFiniteDifferences(model, n(100)),
        *CheckAgainstMultibodyPlant(robot, num=n(200)),
        *CheckConstraintAnnihilation(model, n(500)),
        CheckBEqualsJrS(model, n(200)),
        CheckBdotEtaAgainstAutoDiff(model, n(200)),
        CheckCompiledAgainstGeneric(model, n(200)),
    ]
    if reference.paper_closed_form:
        results.append(CheckSymbolicEndEffectorPosition(model, n(100)))
    else:
        results.append(SkippedCheck(
            "symbolic p_WE(q) = the paper robot's closed form",
            f"only the paper's robot (PioneerCyton5Dof) has this closed form; "
            f"{type(robot).__name__} is checked against Drake's MultibodyPlant above",
            reference="closed form (structural + numeric)"))
    if reference.other_convention is not None:
        results.append(CheckConventionsAgree(model, reference.other_convention().model, n(200)))
    else:
        results.append(SkippedCheck(
            "standard DH = modified DH (X_WE, J)",
            "only the paper's robot is given by DH tables in both conventions",
            reference="second DH table"))
    return results


def FormatChecks(results: Sequence[CheckResult]) -> str:
    """The verification table as text."""
    width = max(len(r.name) for r in results)
    lines = [f"{'check':<{width}}  {'largest error':>13}  {'tolerance':>9}  {'samples':>7}  pass",
             "-" * (width + 42)]
    for r in results:
        if r.skipped is not None:
            lines.append(f"{r.name:<{width}}  skipped: {r.skipped}")
            continue
        lines.append(f"{r.name:<{width}}  {r.max_error:>13.3e}  {r.tolerance:>9.1e}  "
                     f"{r.samples:>7d}  {'yes' if r.passed else 'NO'}")
    failed = [r.name for r in results if not r.passed]
    ran = sum(r.skipped is None for r in results)
    lines.append("-" * (width + 42))
    lines.append(f"{ran - len(failed)} of {ran} checks passed"
                 + (f"; {len(results) - ran} skipped (they do not apply to this robot)"
                    if ran < len(results) else "")
                 + (f"; FAILED: {', '.join(failed)}" if failed else ""))
    return "\n".join(lines)


# ---- dynamics (eqs. 7-8) ---------------------------------------------------------------------
def RandomInputs(model: MobileManipulatorModel, num: int, seed: int = 30) -> np.ndarray:
    """num random τ, uniform in [-5, 5] (N, N m)."""
    num = _Samples(num)
    return np.random.default_rng(seed).uniform(-5.0, 5.0, size=(num, model.num_actuators()))


def CheckReducedVsConstrained(robot: Robot, dynamics: ReducedDynamics | None = None, num: int = 100,
                              seed: int = 31) -> CheckResult:
    """Eq. 8 (reduced) and eq. 7 solved as one KKT system give the same q̈ = S η̇ + Ṡ η.

    Reported: the largest difference relative to the size of q̈ (max norm), per sample. Random
    configurations and inputs give accelerations from ~1e3 (the paper's robot) to ~1e6 (a
    TIAGo wrist, a 5 N m torque on a small inertia; cond(D) up to ~2e7), so an absolute bound
    would depend on the robot. Both solve linear systems with the same D in double precision:
    seen ~1e-15; tolerance 1e-10 (a wrong term in S, Ṡ or A shows as >= 1e-6).
    """
    model = robot.model
    dynamics = dynamics or robot.MakeDynamics()
    err = 0.0
    for q, eta, tau in zip(RandomConfigurations(model, num, seed),
                           RandomActuatorVelocities(model, num, seed),
                           RandomInputs(model, num, seed)):
        qdot = model.CalcQdot(q, eta)
        qddot, _ = dynamics.CalcConstrainedDynamics(q, qdot, tau)
        etadot = dynamics.CalcEtaDot(q, eta, tau)
        qddot_reduced = model.CalcS(q) @ etadot + model.CalcSdot(q, eta) @ eta
        scale = np.max(np.abs(qddot))
        err = max(err, np.max(np.abs(qddot - qddot_reduced)) / scale if scale > 0 else np.max(
            np.abs(qddot_reduced)))
    return CheckResult("reduced (eq. 8) = constrained KKT (eq. 7): qddot (relative)", err, 1e-10,
                       num, "KKT solve with Lagrange multipliers")


def CheckEnergyRate(robot: Robot, dynamics: ReducedDynamics | None = None, num: int = 100,
                    seed: int = 32) -> CheckResult:
    """d/dt (½ηᵀMη + V(q)) along the dynamics (AutoDiffXd time derivative) = input power
    ηᵀSᵀEτ: the constraint force does no work and gravity's work is the loss of the potential
    energy V (Drake's ``CalcPotentialEnergy``; constant for a robot that moves only in the
    horizontal plane, such as the paper's)."""
    model = robot.model
    dynamics = dynamics or robot.MakeDynamics()
    dynamics_ad = dynamics.ToAutoDiffXd()
    multibody_ad = dynamics_ad.multibody_dynamics
    err = 0.0
    for q, eta, tau in zip(RandomConfigurations(model, num, seed),
                           RandomActuatorVelocities(model, num, seed),
                           RandomInputs(model, num, seed)):
        qdot = model.CalcQdot(q, eta)
        etadot = dynamics.CalcEtaDot(q, eta, tau)
        q_ad = np.array([AutoDiffXd(a, np.array([b])) for a, b in zip(q, qdot)], dtype=object)
        e_ad = np.array([AutoDiffXd(a, np.array([b])) for a, b in zip(eta, etadot)],
                        dtype=object)
        energy = dynamics_ad.CalcKineticEnergy(q_ad, e_ad) + multibody_ad.CalcPotentialEnergy(q_ad)
        rate = energy.derivatives()[0] if energy.derivatives().size else 0.0
        power = dynamics.CalcInputPower(q, eta, tau)
        err = max(err, abs(rate - power))
    return CheckResult("d(KE + V)/dt = input power eta^T S^T E tau", err, 1e-10, num,
                       "Drake AutoDiffXd")


def SimulateUnforced(robot: Robot, q0: npt.ArrayLike, eta0: npt.ArrayLike, duration: float,
                     accuracy: float = ENERGY_ACCURACY,
                     dynamics: ReducedDynamics | None = None,
                     integrator: str = CHECK_INTEGRATOR) -> tuple[np.ndarray, np.ndarray]:
    """Simulates the plant with τ = 0 (Drake Simulator; ``integrator``, one of Drake's
    error-controlled schemes, at ``accuracy``); returns (times, x) with x = [q; η] sampled every
    10 ms (``duration`` >= 0.01 s: at least two samples to compare)."""
    from mm_drake.validation import RealNumber

    duration = RealNumber("duration", duration, "s", owner="SimulateUnforced", minimum=0.01)
    accuracy = RealNumber("accuracy", accuracy, "", owner="SimulateUnforced", minimum=0.0,
                          maximum=0.1, strict=True)
    from pydrake.systems.analysis import GetIntegrationSchemes, ResetIntegratorFromFlags, Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

    from mm_drake.systems.closed_loop import DEFAULT_MAX_STEP, GuardAgainstStaleCaches
    from mm_drake.systems.plant import MobileManipulatorPlant

    schemes = GetIntegrationSchemes()
    if integrator not in schemes:
        raise ValueError(f"SimulateUnforced: unknown integrator {integrator!r}; Drake's schemes "
                         f"are {schemes}")
    builder = DiagramBuilder()
    plant = builder.AddSystem(MobileManipulatorPlant(robot, dynamics))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(robot.model.num_actuators())))
    builder.Connect(zero.get_output_port(), plant.GetInputPort("tau"))
    logger = LogVectorOutput(plant.GetOutputPort("state"), builder, 0.01)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    plant.SetStateInContext(plant.GetMyMutableContextFromRoot(context), q0, eta0)
    try:
        ResetIntegratorFromFlags(simulator, integrator, DEFAULT_MAX_STEP).set_target_accuracy(
            accuracy)
    except RuntimeError as e:  # no error estimate (explicit_euler, ...), or not for this system
        raise ValueError(f"SimulateUnforced: the integrator {integrator!r} cannot run an "
                         f"error-controlled simulation of the plant ({e}); give one that can, "
                         f"e.g. {CHECK_INTEGRATOR!r}") from None
    GuardAgainstStaleCaches(context, integrator)
    simulator.AdvanceTo(duration)
    log = logger.FindLog(context)
    return log.sample_times(), log.data()


def CheckEnergyAndConstraintAlongTrajectory(robot: Robot, dynamics: ReducedDynamics | None = None,
                                           duration: float = 10.0,
                                           seed: int = 33, *,
                                           accuracy: float = ENERGY_ACCURACY
                                           ) -> list[CheckResult]:
    """τ = 0 for ``duration`` s from a random state (:func:`SimulateUnforced` at ``accuracy``,
    the plant's own generated eq. 8): the energy KE + V, computed by ``dynamics`` (½ ηᵀ M η and
    Drake's ``CalcPotentialEnergy``), stays constant (its largest change relative to the largest
    kinetic energy along the run, the scale of the energy exchanged; :data:`ENERGY_TOLERANCE`
    at :data:`ENERGY_ACCURACY`: a correct model's drift shrinks with the accuracy, a wrong
    model's does not), and the plant's q̇ at every logged state keeps the constraints, |Aᵀq̇| at
    machine precision (tolerance 1e-14)."""
    model = robot.model
    dynamics = dynamics or robot.MakeDynamics()
    multibody = dynamics.multibody_dynamics
    q0 = RandomConfigurations(model, 1, seed)[0]
    eta0 = RandomActuatorVelocities(model, 1, seed)[0]
    times, x = SimulateUnforced(robot, q0, eta0, duration, accuracy, dynamics)
    n = model.num_positions()
    kinetic = np.array([dynamics.CalcKineticEnergy(x[:n, i], x[n:, i])
                        for i in range(len(times))])
    potential = np.array([multibody.CalcPotentialEnergy(x[:n, i]) for i in range(len(times))])
    energy = kinetic + potential
    drift = float(np.max(np.abs(energy - energy[0])) / np.max(kinetic))
    constraint = 0.0
    if model.num_constraints():
        # q̇ as the plant integrates it (its generated eq. 8), not S η recomputed here.
        plant_derivatives, ws = dynamics.StateDerivativeFunction(), dynamics.CreateWorkspace()
        zero = [0.0] * model.num_actuators()
        constraint = max(float(np.max(np.abs(model.CalcA(x[:n, i]).T @ np.array(
            plant_derivatives(ws, x[:n, i].tolist(), x[n:, i].tolist(), zero)[:n]))))
            for i in range(len(times)))
    name = f"A^T qdot = 0 along the trajectory, {duration:g} s"
    simulator = f"Drake Simulator, {CHECK_INTEGRATOR} at accuracy {accuracy:g}"
    return [
        CheckResult(f"energy conserved (KE + V), tau = 0, {duration:g} s (relative drift)", drift,
                    ENERGY_TOLERANCE, len(times), simulator),
        CheckResult(name, constraint, 1e-14, len(times), simulator)
        if model.num_constraints() else
        SkippedCheck(name, _NO_CONSTRAINT, 1e-14, simulator),
    ]


def RunDynamicsChecks(robot: Robot, quick: bool = False) -> list[CheckResult]:
    """The dynamics checks on a robot (its model and its URDF's dynamics)."""
    dynamics = robot.MakeDynamics()
    num = 25 if quick else 100
    return [
        CheckReducedVsConstrained(robot, dynamics, num),
        CheckEnergyRate(robot, dynamics, num),
        *CheckGeneratedDynamicsAgainstGeneric(robot, dynamics, num),
        *CheckEnergyAndConstraintAlongTrajectory(robot, dynamics, 2.0 if quick else 10.0),
    ]


def CheckGeneratedDynamicsAgainstGeneric(robot: Robot, dynamics: ReducedDynamics | None = None,
                                         num: int = 100, seed: int = 34) -> list[CheckResult]:
    """The generated float functions of eqs. 8, 9 and λ equal the one generic implementation
    run on floats (they are traced from it: any difference is a code-generation error)."""
    from mm_drake.dynamics import reduced as R
    from mm_drake.kinematics.scalar import FLOAT

    model = robot.model
    dynamics = dynamics or robot.MakeDynamics()
    mb, E = dynamics.multibody_dynamics, dynamics.E
    ws = dynamics.CreateWorkspace()
    f_x = dynamics.StateDerivativeFunction()
    f_tau = dynamics.InverseDynamicsTorqueFunction()
    f_lam = dynamics.ConstraintForceFunction()
    err = [0.0, 0.0, 0.0]
    for q, eta, tau in zip(RandomConfigurations(model, num, seed),
                           RandomActuatorVelocities(model, num, seed),
                           RandomInputs(model, num, seed)):
        q, eta, tau = q.tolist(), eta.tolist(), tau.tolist()
        qdot, etadot, _ = R.EtaDot(model, mb, E, ws, q, eta, tau, FLOAT)
        err[0] = max(err[0], np.max(np.abs(np.array(f_x(ws, q, eta, tau)) - (qdot + etadot))))
        tau_g = R.InverseDynamicsTorque(model, mb, E, ws, q, eta, etadot, FLOAT)
        err[1] = max(err[1], np.max(np.abs(np.array(f_tau(ws, q, eta, etadot)) - tau_g)))
        if model.num_constraints():
            lam = R.ConstraintForce(model, mb, E, ws, q, eta, tau, FLOAT)
            err[2] = max(err[2], np.max(np.abs(np.array(f_lam(ws, q, eta, tau)) - lam)))
    return [
        CheckResult("generated eq. 8 (qdot, etadot) = generic", err[0], TOL_EXACT, num,
                    "generic scalar code"),
        CheckResult("generated eq. 9 tau = generic", err[1], TOL_EXACT, num,
                    "generic scalar code"),
        CheckResult("generated lambda = generic", err[2], TOL_EXACT, num,
                    "generic scalar code") if model.num_constraints() else
        SkippedCheck("generated lambda = generic", _NO_CONSTRAINT + " (no lambda)", TOL_EXACT,
                     "generic scalar code"),
    ]


# ---- the closed loop (eqs. 9-11) --------------------------------------------------------------
#: r̃(t) solving eq. 10 for one coordinate from (r̃(0), r̃̇(0)): the closed form the closed-loop
#: checks compare with (``mm_drake.control.gains.FreeErrorResponse``).
AnalyticErrorOfEq10 = FreeErrorResponse


#: The closed-loop checks start this far inside each finite joint range, as a fraction of it.
CHECK_STATE_MARGIN = 0.15


def HasJointLimits(robot: Robot) -> bool:
    """True if some joint of the robot (a coordinate of q other than the base's planar pose
    x, y, φ) has two finite limits (``robot.position_limits()``)."""
    lower, upper = robot.position_limits()
    limited = np.isfinite(lower) & np.isfinite(upper)
    limited[list(robot.model.base.pose_indices())] = False
    return bool(np.any(limited))


def ClosedLoopCheckState(robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """(q0, η0) of the closed-loop checks: the start the robot's ``CheckReference`` gives (the
    paper's robot: the Figure 2 start, B of full rank along the whole Figure 2 circle); for a
    robot without one, of 64 random
    configurations inside its joint limits (:data:`CHECK_STATE_MARGIN` of each finite range away
    from either limit) the one with the largest manipulability, every actuator moving at 0.05
    (m/s or rad/s), from which the checks move the end effector by a few cm and rad
    (:data:`CHECK_INITIAL_OFFSET`, ``_CheckTrajectory``)."""
    model = robot.model
    start = robot.CheckReference().start
    if start is not None:
        return np.array(start[0], dtype=float), np.array(start[1], dtype=float)
    high = model.position_sampling_ranges()
    lower, upper = robot.position_limits()
    finite = np.isfinite(lower) & np.isfinite(upper)
    width = np.where(finite, upper - lower, 0.0)
    lo = np.where(finite, lower + CHECK_STATE_MARGIN * width, -high)
    hi = np.where(finite, upper - CHECK_STATE_MARGIN * width, high)
    candidates = np.random.default_rng(40).uniform(lo, hi, size=(64, len(high)))
    w = [model.CalcManipulability(q) for q in candidates]
    return candidates[int(np.argmax(w))], np.full(model.num_actuators(), 0.05)


#: The closed-loop checks' desired posture starts this far from r(q0) (m or rad per coordinate;
#: for a rotation, the rotation vector taking R_WE(q0) to R_d(0)).
CHECK_INITIAL_OFFSET = (0.03, -0.02, 0.04, 0.04, -0.03, 0.05)


def _CheckTrajectory(robot, q0, duration):
    """The desired posture of the closed-loop checks: for the paper's robot with its planar
    pose, the Figure 2 circle (which its Figure 2 start, :func:`ClosedLoopCheckState`, is made
    for); for every other robot and task a minimum-jerk move of 0.05 (m or rad) in every
    coordinate, starting :data:`CHECK_INITIAL_OFFSET` away from r(q0) (so the error starts
    non-zero and the motion stays near the start, inside the joint limits); for a pose on SO(3)
    the same as a :class:`~mm_drake.trajectories.PosePointToPoint`, the rotation by the
    rotation vectors' offsets. (The circle about the world's origin from another robot's start,
    metres away, would swing its arm through its limits.)"""
    from pydrake.math import RigidTransform, RotationMatrix

    from mm_drake.kinematics.scalar import FLOAT
    from mm_drake.kinematics.so3 import ExpSO3
    from mm_drake.trajectories import Circle, PointToPoint, PosePointToPoint

    model = robot.model
    circle = robot.CheckReference().planar_circle
    if model.task.name == "planar_pose" and circle is not None:
        center, radius, period = circle
        return Circle(list(center), radius, period, duration=duration)
    p = model.num_task_coordinates()
    if model.task.rotation_rows:
        def Rotation(phi):
            return RotationMatrix(np.array(ExpSO3(list(phi), FLOAT)).reshape(3, 3))

        X0 = model.CalcEndEffectorPose(q0)
        offset = np.array(CHECK_INITIAL_OFFSET)
        start = RigidTransform(Rotation(offset[3:]) @ X0.rotation(),
                               X0.translation() + offset[:3])
        end = RigidTransform(Rotation([0.05, 0.05, 0.05]) @ start.rotation(),
                             start.translation() + 0.05)
        return PosePointToPoint(start, end, duration, hold=True)
    r0 = model.CalcPosture(q0) + np.resize(CHECK_INITIAL_OFFSET, p)
    return PointToPoint(r0, r0 + 0.05, duration, hold=True)


def _InitialError(model, trajectory, q0, eta0):
    """(e(0), ė(0)) computed without the controller: for a pose on SO(3) the rotation error by
    Drake (``RotationMatrix``, ``AngleAxis``) and its rate J_l(e)⁻¹ (ω_d − R_e ω) by the model;
    else r_d − r (angles wrapped) and ṙ_d − B η."""
    r_d = trajectory.value(0.0)[:, 0]
    rdot_d = trajectory.EvalDerivative(0.0, 1)[:, 0]
    if not model.task.rotation_rows:
        return (model.WrapPostureError(r_d - model.CalcPosture(q0)),
                rdot_d - model.CalcB(q0) @ eta0)
    X = model.CalcEndEffectorPose(q0)
    X_d = trajectory.CalcPose(0.0)
    angle_axis = (X_d.rotation() @ X.rotation().inverse()).ToAngleAxis()
    e0 = np.concatenate([X_d.translation() - X.translation(),
                         angle_axis.angle() * angle_axis.axis()])
    return e0, model.CalcTaskErrors(q0, eta0, r_d, rdot_d)[1]


def CheckClosedLoop(robot: Robot, duration: float = 6.0,
                    accuracy: float = CLOSED_LOOP_ACCURACY, *,
                    plant_dynamics: ReducedDynamics | None = None) -> list[CheckResult]:
    """One closed-loop run (:data:`CHECK_INTEGRATOR` at ``accuracy``), checked: the task error
    against eq. 10 (see :func:`CheckClosedLoopAgainstEq10`) and, for a robot with joint limits,
    the smallest margin of any joint to its limits along the run (must stay >= 0: every logged
    q inside ``robot.position_limits()``). The null-space term is ``"joint_limits"`` for a robot
    with joint limits, else ``"manipulability"``. ``duration`` >= 0.1 s (the run is logged every
    10 ms: at least ten samples to compare with eq. 10). The controller runs on
    ``robot.MakeDynamics()``; so does the plant unless ``plant_dynamics`` is given (eq. 10 holds
    for a perfect model only: other plant dynamics are a model error, which the check must
    report)."""
    from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate
    from mm_drake.validation import RealNumber

    duration = RealNumber("duration", duration, "s", owner="CheckClosedLoop", minimum=0.1)
    model = robot.model
    p = model.num_task_coordinates()
    kp, kd = np.resize([4.0, 9.0, 6.0], p), np.resize([4.0, 3.0, 7.0], p)
    q0, eta0 = ClosedLoopCheckState(robot)
    trajectory = _CheckTrajectory(robot, q0, duration)
    e0, ed0 = _InitialError(model, trajectory, q0, eta0)
    limited = HasJointLimits(robot)
    dynamics = robot.MakeDynamics()
    if plant_dynamics is None:
        plant_dynamics = dynamics
    closed_loop = BuildClosedLoop(robot, trajectory, kp, kd, plant_dynamics=plant_dynamics,
                                  controller_dynamics=dynamics,
                                  null_space="joint_limits" if limited else "manipulability")
    result = Simulate(closed_loop, duration, q0=q0, eta0=eta0, integrator=CHECK_INTEGRATOR,
                      accuracy=accuracy)
    analytic = np.column_stack([AnalyticErrorOfEq10(result.times, e0[i], ed0[i], kp[i], kd[i])
                                for i in range(p)])
    err = float(np.max(np.abs(result.posture_error - analytic)))
    results = [CheckResult(f"closed loop = analytic eq. 10 error, {duration:g} s", err,
                           CLOSED_LOOP_TOLERANCE, len(result.times),
                           f"closed form; {CHECK_INTEGRATOR} at accuracy {accuracy:g}")]
    if limited:
        results.append(CheckResult(
            f"closed loop: joints inside their limits, {duration:g} s (smallest margin, lower "
            "bound)", JointLimitMargin(robot, result.q), 0.0, len(result.times),
            "robot.position_limits() (the URDF's)", bound="lower"))
    return results


def CheckClosedLoopAgainstEq10(robot: Robot, duration: float = 6.0,
                               accuracy: float = CLOSED_LOOP_ACCURACY) -> CheckResult:
    """With a perfect model and B of full rank, the logged task error of the closed loop equals
    the analytic solution of eq. 10 from the same initial error and rate, per coordinate
    (K_p = diag(4, 9, 6, ...), K_d = diag(4, 3, 7, ...): critically, under- and over-damped).
    The initial error and rate are computed independently of the controller
    (:func:`_InitialError`; for a pose on SO(3) in the coordinates
    e = (p_d − p_WE, Log(R_d R_WEᵀ))). Tolerance :data:`CLOSED_LOOP_TOLERANCE`."""
    return CheckClosedLoop(robot, duration, accuracy)[0]


def CheckLinearizedEigenvalues(robot: Robot) -> CheckResult:
    """Drake's Linearize (AutoDiffXd) of the closed loop at rest, regulating r_d = r(q0):
    2p eigenvalues are the roots of s² + k_d s + k_p per task coordinate (K_p = diag(4, 9,
    16, ...), K_d = diag(5, 5, 6, ...)); reported: the largest distance to the nearest
    prescribed root (each matched once). Tolerance 1e-6."""
    from pydrake.systems.framework import InputPortSelection, OutputPortSelection
    from pydrake.systems.primitives import Linearize

    from mm_drake.systems.closed_loop import BuildClosedLoop
    from mm_drake.trajectories import Constant

    model = robot.model
    p = model.num_task_coordinates()
    q0 = robot.CheckReference().linearization_q
    q0 = ClosedLoopCheckState(robot)[0] if q0 is None else np.array(q0, dtype=float)
    kp, kd = np.resize([4.0, 9.0, 16.0], p), np.resize([5.0, 5.0, 6.0], p)
    closed_loop = BuildClosedLoop(robot, Constant(model.CalcPosture(q0)), kp, kd,
                                  null_space="damping", log_period=1.0)
    context = closed_loop.diagram.CreateDefaultContext()
    closed_loop.plant.SetStateInContext(closed_loop.plant.GetMyMutableContextFromRoot(context),
                                        q0, np.zeros(model.num_actuators()))
    linear = Linearize(closed_loop.diagram, context, InputPortSelection.kNoInput,
                       OutputPortSelection.kNoOutput)
    found = list(np.linalg.eigvals(linear.A()))
    err = 0.0
    for k_p, k_d in zip(kp, kd):
        for root in np.roots([1.0, k_d, k_p]):
            i = int(np.argmin([abs(f - root) for f in found]))
            err = max(err, abs(found.pop(i) - root))
    return CheckResult("Linearize(closed loop): task eigenvalues = roots of s^2+kd s+kp", err,
                       1e-6, 2 * p, "Drake Linearize (AutoDiffXd)")


def RunClosedLoopChecks(robot: Robot, quick: bool = False) -> list[CheckResult]:
    """The closed-loop checks on a robot (:func:`CheckClosedLoop`: eq. 10, and the joint limits
    where the robot has some; :func:`CheckLinearizedEigenvalues`)."""
    return [*CheckClosedLoop(robot, duration=3.0 if quick else 6.0),
            CheckLinearizedEigenvalues(robot)]


#: The tasks whose robots also get the closed-loop checks (:func:`RunChecks`).
CLOSED_LOOP_CHECKED_TASKS = ("planar_pose", "pose", "pose_so3")


def RunChecks(robot: Robot, quick: bool = False) -> list[CheckResult]:
    """Every check of a robot, as ``mm-drake verify`` runs them: the kinematic and dynamics
    checks, and the closed-loop checks for a task of :data:`CLOSED_LOOP_CHECKED_TASKS`."""
    results = RunKinematicChecks(robot, quick=quick) + RunDynamicsChecks(robot, quick=quick)
    if robot.model.task.name in CLOSED_LOOP_CHECKED_TASKS:
        results += RunClosedLoopChecks(robot, quick=quick)
    return results
