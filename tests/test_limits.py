"""Actuator limits: read from the robot description, respected by the controller by scaling the
commanded acceleration (mm_drake.control.limits), reported in the outputs."""

import numpy as np
import pytest

from mm_drake.control.limits import (
    VELOCITY_HORIZON,
    ClampToVelocityLimits,
    ScaleToEffortLimits,
)
from mm_drake.dynamics.limits import ActuatorLimits
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.robots import PioneerCyton5Dof, Tiago
from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate
from mm_drake.systems.controller import TaskSpaceControl, TaskSpaceController
from mm_drake.trajectories import Circle

INF = float("inf")


@pytest.fixture(scope="module")
def wheel_pioneer():
    return PioneerCyton5Dof(wheel_level=True)


def test_limits_come_from_the_descriptions(wheel_pioneer):
    limits = wheel_pioneer.ActuatorLimits()
    assert limits.names == ("theta_Ldot", "theta_Rdot", "theta4dot", "theta5dot")
    # The wheels: an estimated 2.925 N m; the published 1.2 m/s over the 0.0975 m radius.
    assert limits.effort == (2.925, 2.925, 2.5, 2.5)
    assert limits.velocity == (12.3077, 12.3077, 5.76, 5.76)
    tiago = Tiago(wheel_level=True).ActuatorLimits()
    assert tiago.effort[:2] == (6.0, 6.0) and tiago.velocity[:2] == (10.152284264,) * 2
    assert tiago.effort[3] == 39.0  # arm_1_joint's <limit effort>
    # A base-level drive's v is the rate of no joint: no limit.
    base = PioneerCyton5Dof().ActuatorLimits()
    assert base.effort[0] == INF and base.effort[2:] == (2.5, 2.5)


def test_actuator_limits_reject_bad_values():
    with pytest.raises(ValueError, match="effort has 1 entries"):
        ActuatorLimits(("a", "b"), (1.0,), (1.0, 1.0))
    with pytest.raises(ValueError, match="must be > 0"):
        ActuatorLimits(("a",), (0.0,), (1.0,))
    with pytest.raises(ValueError, match="must be > 0"):
        ActuatorLimits(("a",), (1.0,), (float("nan"),))


def test_effort_scaling_is_the_largest_feasible_and_keeps_the_direction():
    rng = np.random.default_rng(5)
    limits = ActuatorLimits(("a", "b", "c"), (2.0, 3.0, INF), (INF, INF, INF))
    effort = np.array(limits.effort)
    active = 0
    for _ in range(500):
        tau0 = rng.uniform(-1.5, 1.5, 3)
        a = rng.uniform(-20, 20, 3)
        delta = rng.uniform(-4, 4, 3)
        tau, a_s, s = ScaleToEffortLimits(limits, tau0.tolist(), (tau0 + delta).tolist(),
                                          a.tolist())
        assert 0.0 <= s <= 1.0
        np.testing.assert_allclose(tau, tau0 + s * delta, atol=1e-14)
        np.testing.assert_allclose(a_s, s * a, atol=1e-14)
        assert np.all(np.abs(tau) <= effort * (1 + 1e-12))
        if s < 1.0:
            active += 1
            bigger = tau0 + min(1.0, s + 1e-9) * delta
            assert np.any(np.abs(bigger) > effort)
    assert active > 100


def test_effort_scaling_when_even_zero_is_past_a_limit():
    limits = ActuatorLimits(("a", "b"), (1.0, 1.0), (INF, INF))
    tau, a_s, s = ScaleToEffortLimits(limits, [1.5, 0.2], [2.0, 0.4], [1.0, 1.0])
    assert s == 0.0 and tau == [1.0, 0.2] and a_s == [0.0, 0.0]


def test_speed_limits_hold_back_only_the_actuators_at_their_limit():
    h = VELOCITY_HORIZON
    limits = ActuatorLimits(("a", "b", "c"), (INF, INF, INF), (1.0, 1.0, INF))
    # a at its limit, told to go faster: held at 0; b and c keep the command.
    a_c, kept = ClampToVelocityLimits(limits, [1.0, 0.2, 9.0], [3.0, -2.0, 5.0])
    assert a_c == [0.0, -2.0, 5.0] and kept == 0.0
    # Approaching it: the approach slowed to reach the limit in h; the fraction kept reported.
    a_c, kept = ClampToVelocityLimits(limits, [0.9, 0.0, 0.0], [3.0, 0.0, 0.0])
    assert a_c[0] == pytest.approx(0.1 / h) and kept == pytest.approx(1.0 / 3.0)
    # Past it: brought back, even against a command that would slow it less.
    a_c, kept = ClampToVelocityLimits(limits, [1.2, -1.3, 0.0], [-1.0, 0.5, 0.0])
    assert a_c[0] == pytest.approx(-0.2 / h) and a_c[1] == pytest.approx(0.3 / h)
    # Within the limits: nothing changes.
    a_c, kept = ClampToVelocityLimits(limits, [0.0, 0.0, 0.0], [2.0, -3.0, 1.0])
    assert a_c == [2.0, -3.0, 1.0] and kept == 1.0


def test_generated_limited_control_equals_the_generic(wheel_pioneer):
    dyn = wheel_pioneer.MakeDynamics()
    c = TaskSpaceController(wheel_pioneer, 4.0, 4.0, actuator_limits=True)
    assert c.actuator_limits == wheel_pioneer.ActuatorLimits()
    assert c.HasOutputPort("limit_scale")
    fn = c.ControlFunction()
    ws = dyn.CreateWorkspace()
    rng = np.random.default_rng(2)
    scales = []
    for _ in range(30):
        q = rng.uniform(-2, 2, 7).tolist()
        eta = rng.uniform(-3, 3, 4).tolist()
        rd, rv, ra = (rng.uniform(-1, 1, 3).tolist() for _ in range(3))
        generic = TaskSpaceControl(c.law, dyn, ws, q, eta, rd, rv, ra, FLOAT, c.actuator_limits)
        generated = fn(ws, q, eta, rd, rv, ra)
        for x, y in zip(generic, generated):
            np.testing.assert_array_equal(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        scales.append(generated[6])
        # τ produces the scaled acceleration: eq. 9 is affine in a.
        np.testing.assert_allclose(dyn.CalcEtaDot(q, eta, generated[0]), generated[5],
                                   rtol=1e-9, atol=1e-9)
    assert min(scales) < 1.0 and max(scales) == 1.0
    ad = c.ToAutoDiffXd()
    assert ad.actuator_limits is c.actuator_limits
    with pytest.raises(ValueError, match="actuator_limits has 2 actuators"):
        TaskSpaceController(wheel_pioneer, 4.0, 4.0,
                            actuator_limits=ActuatorLimits(("a", "b"), (1, 1), (1, 1)))
    with pytest.raises(ValueError, match="actuator_limits must be"):
        TaskSpaceController(wheel_pioneer, 4.0, 4.0, actuator_limits="yes")


def test_a_scenario_asking_too_much_degrades_gracefully(wheel_pioneer):
    """A 1 m circle in 7 s (0.9 m/s), starting on it at rest with stiff gains: unlimited, the
    start needs 1.4 times the wheels' torque; limited, τ and η stay within the limits, the
    output says when (the first 1.6 s), the tracking falls behind a little more and then
    converges as the unlimited run does."""
    traj = Circle([0.0, 0.0], 1.0, 7.0, dim=3)
    q0 = np.zeros(7)
    q0[:3] = 1.0, -0.318, np.pi / 2  # the end effector on r_d(0), the arm straight ahead
    limits = wheel_pioneer.ActuatorLimits()
    free = Simulate(BuildClosedLoop(wheel_pioneer, traj, 16.0, 8.0), 5.0, q0=q0)
    assert np.max(np.abs(free.tau[:, :2])) > 1.3 * limits.effort[0]
    assert free.limit_scale is None and "limit_scale" not in free.Arrays()
    closed_loop = BuildClosedLoop(wheel_pioneer, traj, 16.0, 8.0, actuator_limits=True)
    res = Simulate(closed_loop, 5.0, q0=q0)
    violations = limits.Violations(res.tau, res.eta, tol=1e-9)
    assert max(violations["effort"]) == 0.0 and max(violations["velocity"]) == 0.0
    assert np.max(np.abs(res.tau[:, :2])) == pytest.approx(limits.effort[0], rel=1e-9)
    active = res.times[res.limit_scale < 1.0]
    assert 0.0 < res.stats["limit_active_fraction"] < 0.5 and active.max() < 2.5
    assert res.limit_scale.min() < 0.5 and res.limit_scale[-1] == 1.0
    assert res.units["limit_scale"] == "-"
    worst_free = np.max(np.abs(free.posture_error[:, 1]))
    worst = np.max(np.abs(res.posture_error[:, 1]))
    assert worst_free < worst < 1.5 * worst_free
    assert np.max(np.abs(res.posture_error[-1])) < 1e-3
    # The controller's port gives the scale the logged signals report.
    from pydrake.systems.analysis import Simulator

    sim = Simulator(closed_loop.diagram)
    ctx = sim.get_mutable_context()
    closed_loop.plant.SetStateInContext(closed_loop.plant.GetMyMutableContextFromRoot(ctx), q0,
                                        np.zeros(4))
    port = closed_loop.controller.GetOutputPort("limit_scale")
    s0 = port.Eval(closed_loop.controller.GetMyContextFromRoot(ctx))[0]
    assert s0 == pytest.approx(res.limit_scale[0], abs=1e-12)
