"""The verification's simulations, cheap on every robot and still checks (issue 16): the Panda on
the PMB-2 base, whose arm folds under gravity and whips its light distal links, took 29.5 s for
the energy check's unforced run with Drake's default runge_kutta3 at accuracy 1e-10; the checks
now run runge_kutta5 (mm_drake.analysis.verification.CHECK_INTEGRATOR), and their tolerances are
tighter. Speed is measured in benchmarks/bench_verify.py; here: each rewritten check still fails
on a wrong model, and the reasons the scheme is the right one hold.

Wrong models, each what the plant integrates while the check's references stay the correct
robot's (the energy from ½ ηᵀ M η and Drake's CalcPotentialEnergy; eq. 10's closed form for a
controller on the correct model): the Coriolis and centrifugal terms of eq. 8 scaled by 1 + ε
(η̇ + ε (η̇(q, η) − η̇(q, 0)): that difference is −M⁻¹ Sᵀ (D Ṡ + C S) η), one link's mass 1 %
heavier in the URDF (panda_link5), every mass 1 % heavier (the closed loop: the controller's
model is then off; an unforced run does not change when every mass does), and a base that slips
sideways at 1e-9 m/s (q̇ ≠ S η). Thresholds: each wrong model's error must exceed its check's
tolerance 100 times over (measured: 1e3 to 1e7 times), so the checks catch far smaller errors.
"""

import copy
import xml.etree.ElementTree as ET

import numpy as np
import pytest
from pydrake.systems.framework import InputPortSelection, OutputPortSelection
from pydrake.systems.primitives import FirstOrderTaylorApproximation

from mm_drake.analysis import verification as V
from mm_drake.robots import PMB2_BASE_URDF, FromUrdf, MountArm
from mm_drake.systems.plant import MobileManipulatorPlant

PANDA = "package://example-robot-data/robots/panda_description/urdf/panda.urdf"
PMB2_WHEELS = ("wheel_left_joint", "wheel_right_joint")
#: The energy check's run in `verify --quick` (2 s) and the closed loop's (3 s); the wrong models
#: show within 1 s of closed loop.
QUICK_ENERGY, QUICK_LOOP, SHORT_LOOP = 2.0, 3.0, 1.0


def _Panda(urdf):
    return FromUrdf(urdf, base="differential_drive", end_effector="panda_hand_tcp",
                    wheel_joints=PMB2_WHEELS)


@pytest.fixture(scope="module")
def panda_urdf(tmp_path_factory):
    """example-robot-data's Panda on the PMB-2's mount_link (as tests/test_real_robots.py)."""
    return MountArm(PANDA, PMB2_BASE_URDF, parent_link="mount_link", xyz=(0.03, -0.02, 0.01),
                    rpy=(0.1, -0.2, 0.3), out=tmp_path_factory.mktemp("panda") / "panda.urdf")


@pytest.fixture(scope="module")
def panda(panda_urdf):
    return _Panda(panda_urdf)


@pytest.fixture(scope="module")
def heavier_link(panda_urdf, tmp_path_factory):
    """The Panda with panda_link5's mass 1 % more in its URDF (the inertia tensor kept)."""
    tree = ET.parse(panda_urdf)
    (mass,) = [link.find("inertial/mass") for link in tree.getroot().iter("link")
               if link.get("name") == "panda_link5"]
    mass.set("value", repr(1.01 * float(mass.get("value"))))
    path = tmp_path_factory.mktemp("heavier") / "panda_heavier_link5.urdf"
    tree.write(path)
    return _Panda(path)


def _Integrating(dynamics, derivatives):
    """A copy of ``dynamics`` (the energy, M, V unchanged) whose generated eq. 8, the function
    MobileManipulatorPlant integrates, is ``derivatives(f, ws, q, eta, tau)``, ``f`` the
    correct one."""
    f = dynamics.StateDerivativeFunction()
    wrong = copy.copy(dynamics)  # robot.MakeDynamics() is shared: never change it
    wrong.StateDerivativeFunction = lambda: (
        lambda ws, q, eta, tau: tuple(derivatives(f, ws, q, eta, tau)))
    return wrong


def _WrongCoriolis(dynamics, eps):
    def Derivatives(f, ws, q, eta, tau):
        xdot = np.array(f(ws, q, eta, tau))
        at_rest = np.array(f(ws, q, [0.0] * len(eta), tau))
        n = len(q)
        xdot[n:] += eps * (xdot[n:] - at_rest[n:])
        return xdot
    return _Integrating(dynamics, Derivatives)


def _OtherMasses(dynamics, other):
    """``dynamics`` integrating ``other``'s eq. 8 (the same joints, other inertial values)."""
    other_dynamics = other.MakeDynamics()
    f_other, ws_other = other_dynamics.StateDerivativeFunction(), other_dynamics.CreateWorkspace()
    return _Integrating(dynamics, lambda f, ws, q, eta, tau: f_other(ws_other, q, eta, tau))


def _Slipping(dynamics, speed):
    def Derivatives(f, ws, q, eta, tau):
        xdot = np.array(f(ws, q, eta, tau))
        xdot[:2] += speed * np.array([-np.sin(q[2]), np.cos(q[2])])  # sideways
        return xdot
    return _Integrating(dynamics, Derivatives)


# ---- the energy check ------------------------------------------------------------------------
def test_the_energy_check_passes_on_the_panda_with_the_tighter_tolerance(panda):
    energy, constraint = V.CheckEnergyAndConstraintAlongTrajectory(panda, duration=QUICK_ENERGY)
    assert energy.passed and energy.tolerance == V.ENERGY_TOLERANCE == 1e-9, energy
    assert V.CHECK_INTEGRATOR in energy.reference and "1e-10" in energy.reference
    assert constraint.passed and constraint.max_error <= 1e-14, constraint


@pytest.mark.parametrize("wrong", ["coriolis", "link_mass"])
def test_the_energy_check_catches_a_wrong_model(panda, heavier_link, wrong):
    dynamics = panda.MakeDynamics()
    integrated = (_WrongCoriolis(dynamics, 1e-6) if wrong == "coriolis" else
                  _OtherMasses(dynamics, heavier_link))
    energy, constraint = V.CheckEnergyAndConstraintAlongTrajectory(panda, integrated,
                                                                   QUICK_ENERGY)
    assert not energy.passed and energy.max_error > 100 * V.ENERGY_TOLERANCE, energy
    assert constraint.passed, constraint  # q̇ = S η still: the constraint is not what is wrong


def test_the_constraint_row_catches_a_base_that_slips(panda):
    """The row reads the q̇ the plant integrates (before: S η recomputed, which could not
    fail); a sideways slip of 1e-9 m/s keeps the energy (V does not depend on x, y)."""
    slipping = _Slipping(panda.MakeDynamics(), 1e-9)
    energy, constraint = V.CheckEnergyAndConstraintAlongTrajectory(panda, slipping, QUICK_ENERGY)
    assert not constraint.passed and constraint.max_error == pytest.approx(1e-9, rel=1e-6)
    assert energy.passed, energy


def test_a_correct_models_drift_is_the_integrators_and_a_wrong_models_its_own(panda):
    """Over 0.5 s (before the fold's chaos makes runs at different accuracies part): the
    correct model's drift falls with the accuracy, by more than 30 per factor 100 (down to
    round-off); a Coriolis term wrong by 1e-5 drifts the same at every accuracy, to 1e-4 of
    itself: the drift measures the model, not the scheme."""
    dynamics = panda.MakeDynamics()
    wrong = _WrongCoriolis(dynamics, 1e-5)

    def Drift(d, accuracy):
        return V.CheckEnergyAndConstraintAlongTrajectory(panda, d, 0.5, accuracy=accuracy)[0]

    correct = [Drift(dynamics, a).max_error for a in (1e-8, 1e-10, 1e-12)]
    assert correct[0] > 30 * correct[1] > 900 * correct[2], correct
    assert correct[1] < V.ENERGY_TOLERANCE / 100, correct
    drifts = [Drift(wrong, a).max_error for a in (1e-8, 1e-10, 1e-12)]
    assert np.ptp(drifts) < 1e-4 * drifts[-1] and drifts[-1] > 1e-6, drifts


def test_the_unforced_run_is_not_stiff(panda):
    """The linearization of the plant (Drake's FirstOrderTaylorApproximation, AutoDiffXd) at the
    states of the energy check's run: its fastest mode's time constant 1/max|λ| stays longer than
    the longest step the run takes (10 ms, its log period), so every step resolves every mode and
    stability never limits the step (h |λ| < 1, inside the stability region of any explicit
    Runge-Kutta scheme of order >= 3): the steps are the accuracy's, and an implicit scheme would
    not lengthen them."""
    model = panda.model
    q0 = V.RandomConfigurations(model, 1, 33)[0]  # the check's start (seed 33)
    eta0 = V.RandomActuatorVelocities(model, 1, 33)[0]
    times, x = V.SimulateUnforced(panda, q0, eta0, QUICK_ENERGY)
    plant = MobileManipulatorPlant(panda)
    context = plant.CreateDefaultContext()
    plant.get_tau_input_port().FixValue(context, np.zeros(model.num_actuators()))
    fastest = 0.0
    for state in x.T[::4]:
        context.SetContinuousState(state)
        A = FirstOrderTaylorApproximation(plant, context, InputPortSelection.kNoInput,
                                          OutputPortSelection.kNoOutput).A()
        fastest = max(fastest, float(np.max(np.abs(np.linalg.eigvals(A)))))
    assert fastest > 5.0  # the arm does move fast (a rate of a few rad/s at the start)
    assert fastest * (times[1] - times[0]) < 1.0, fastest


def test_the_unforced_run_refuses_a_scheme_without_error_control(panda):
    q0, eta0 = np.zeros(panda.model.num_positions()), np.zeros(panda.model.num_actuators())
    with pytest.raises(ValueError, match=r"SimulateUnforced: unknown integrator 'rk45'; Drake's "
                                         r"schemes are \[.*'runge_kutta5'"):
        V.SimulateUnforced(panda, q0, eta0, 0.1, integrator="rk45")
    with pytest.raises(ValueError, match=r"SimulateUnforced: the integrator 'explicit_euler' "
                                         r"cannot run an error-controlled simulation of the "
                                         r"plant \(.*accuracy.*\); give one that can, e\.g\. "
                                         r"'runge_kutta5'"):
        V.SimulateUnforced(panda, q0, eta0, 0.1, integrator="explicit_euler")


# ---- the closed loop -------------------------------------------------------------------------
def test_the_closed_loop_check_passes_on_the_panda_with_the_tighter_tolerance(panda):
    eq10, limits = V.CheckClosedLoop(panda, duration=QUICK_LOOP)
    assert eq10.passed and eq10.tolerance == V.CLOSED_LOOP_TOLERANCE == 1e-9, eq10
    assert V.CHECK_INTEGRATOR in eq10.reference
    assert limits.passed, limits


@pytest.mark.parametrize("wrong", ["every_mass", "coriolis", "link_mass"])
def test_the_closed_loop_check_catches_a_plant_unlike_the_controllers_model(panda, heavier_link,
                                                                          wrong):
    dynamics = panda.MakeDynamics()
    plant = {"every_mass": lambda: panda.MakeDynamics(mass_scale=1.01),
             "coriolis": lambda: _WrongCoriolis(dynamics, 1e-4),
             "link_mass": lambda: _OtherMasses(dynamics, heavier_link)}[wrong]()
    eq10 = V.CheckClosedLoop(panda, duration=SHORT_LOOP, plant_dynamics=plant)[0]
    assert not eq10.passed and eq10.max_error > 100 * V.CLOSED_LOOP_TOLERANCE, eq10


def test_the_closed_loop_check_refuses_another_robots_plant(panda, heavier_link):
    with pytest.raises(ValueError, match="the dynamics were built on another model"):
        V.CheckClosedLoop(panda, duration=SHORT_LOOP, plant_dynamics=heavier_link.MakeDynamics())


def test_what_the_verification_knows_of_a_robot_the_robot_declares():
    """The checks that only the paper's robot has (its closed form, Table 1 in the other DH
    convention, the Figure 2 start) come from its CheckReference, not from its type: a robot
    without one gets the generic start and the two checks skipped with their reason."""
    from mm_drake.analysis import verification as V
    from mm_drake.robots import PioneerCyton5Dof
    from mm_drake.robots.robot import CheckReference

    paper = PioneerCyton5Dof()
    reference = paper.CheckReference()
    assert reference.paper_closed_form and reference.other_convention().convention == "modified"
    q0, eta0 = V.ClosedLoopCheckState(paper)
    assert tuple(q0) == reference.start[0] == (0.90, -0.40, 1.45, 0.25, -0.25)
    wheel = PioneerCyton5Dof(wheel_level=True)
    q0, eta0 = V.ClosedLoopCheckState(wheel)
    assert len(q0) == 7 and len(eta0) == 4  # the wheels at 0, rolling at (v, φ̇)

    class Plain(PioneerCyton5Dof):
        def CheckReference(self):
            return CheckReference()

    plain = Plain()
    names = {r.name: r for r in V.RunKinematicChecks(plain, quick=True)}
    assert names["symbolic p_WE(q) = the paper robot's closed form"].skipped
    assert names["standard DH = modified DH (X_WE, J)"].skipped
    q0, _ = V.ClosedLoopCheckState(plain)
    lower, upper = plain.position_limits()
    assert np.all(q0 >= lower) and np.all(q0 <= upper)
    assert tuple(q0) != reference.start[0]
