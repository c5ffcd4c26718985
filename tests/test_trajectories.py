"""Tests of mm_drake.trajectories: the desired r_d, ṙ_d, r̈_d of eqs. 10-11.

Finite-difference tolerances. The central difference D_h f(t) = (f(t+h) − f(t−h)) / 2h differs
from f'(t) by h²/6 · f'''(ξ) for some ξ in [t−h, t+h], plus rounding of about ε |f| / h. With
h = 1e-4 s the rounding term is below 1e-10 for the values used here, so each check allows
1.5 · h²/6 · M + 1e-9, with M a bound on the next derivative (|r'''| when comparing D_h r with
ṙ, |r''''| when comparing D_h ṙ with r̈, |r^(5)| when comparing D_h r̈ with r⃛), worked out in
closed form for each case below (the lemniscate's yaw: from its symbolic derivatives).
"""

import copy
import math
import re

import numpy as np
import pytest
from pydrake.symbolic import Variable, atan2, cos
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from mm_drake.trajectories import (
    Circle,
    Constant,
    DesiredTrajectory,
    EvalDesired,
    Lemniscate,
    PointToPoint,
    Waypoints,
)

H = 1e-4  # s, the finite-difference step.
RNG_SEED = 7

# A circle the paper's end effector can reach and the base can follow: 0.3 m radius, 2 s per
# revolution (0.94 m/s, under the Pioneer's 1.2 m/s).
R, T_CIRCLE = 0.3, 2.0
W_CIRCLE = 2.0 * math.pi / T_CIRCLE
A, T_LEMNISCATE = 0.3, 4.0
W_LEMNISCATE = 2.0 * math.pi / T_LEMNISCATE
R0 = np.array([0.1, -0.2, 0.3])
R1 = np.array([0.4, 0.1, -0.5])
T_MOVE = 1.5
WAYPOINT_TIMES = np.array([0.0, 0.7, 1.5, 2.6, 3.0])
WAYPOINTS = np.array(
    [[0.0, 0.0, 0.0], [0.2, 0.1, 0.5], [0.3, -0.1, 1.0], [0.1, -0.2, 0.4], [0.0, 0.0, 0.0]]
)


def _LemniscateYawDerivativesInTheta():
    """g(θ) and its θ-derivatives to order 5, for the tangent yaw φ = g(θ) of the Gerono
    lemniscate, from pydrake.symbolic: an independent check of the closed form."""
    theta = Variable("theta")
    # The velocity direction is (cos θ, cos 2θ); its angle measured from −π/2.
    g = [atan2(cos(theta), -cos(2 * theta)) - math.pi / 2]
    for _ in range(5):
        g.append(g[-1].Differentiate(theta))
    return lambda th, n: g[n].Evaluate({theta: th})


_G = _LemniscateYawDerivativesInTheta()
_THETA_GRID = np.linspace(0.0, 2.0 * math.pi, 721)
_G3_MAX = max(abs(_G(th, 3)) for th in _THETA_GRID) * 1.05  # a 0.5° grid; 5 % margin.
_G4_MAX = max(abs(_G(th, 4)) for th in _THETA_GRID) * 1.05
_G5_MAX = max(abs(_G(th, 5)) for th in _THETA_GRID) * 1.05


def _PointToPointBounds():
    delta = np.abs(R1 - R0)
    # s''' = 60 − 360τ + 360τ² has |s'''| ≤ 60, s'''' = −360 + 720τ has |s''''| ≤ 360.
    return 60.0 * delta / T_MOVE**3, 360.0 * delta / T_MOVE**4


def _WaypointBounds():
    pp = Waypoints(WAYPOINT_TIMES, WAYPOINTS).piecewise_polynomial()
    mids = 0.5 * (WAYPOINT_TIMES[:-1] + WAYPOINT_TIMES[1:])
    # Cubic segments: r''' is constant on each, r'''' = 0 inside them.
    m3 = np.max(np.abs([pp.EvalDerivative(t, 3)[:, 0] for t in mids]), axis=0)
    return m3, np.zeros(3)


# name -> (factory, sample span (t_lo, t_hi), M3 per row, M4 per row)
CASES = {
    "circle_tangent": (
        lambda: Circle([0.1, -0.2], R, T_CIRCLE, phase=0.3, t0=0.5),
        (0.5, 0.5 + 3 * T_CIRCLE),
        np.array([R * W_CIRCLE**3, R * W_CIRCLE**3, 0.0]),
        np.array([R * W_CIRCLE**4, R * W_CIRCLE**4, 0.0]),
    ),
    "circle_constant_yaw": (
        lambda: Circle([0.0, 0.0], R, T_CIRCLE, heading=0.4),
        (0.0, 2 * T_CIRCLE),
        np.array([R * W_CIRCLE**3, R * W_CIRCLE**3, 0.0]),
        np.array([R * W_CIRCLE**4, R * W_CIRCLE**4, 0.0]),
    ),
    "circle_xy": (
        lambda: Circle([0.0, 0.0], R, T_CIRCLE, dim=2),
        (0.0, 2 * T_CIRCLE),
        np.array([R * W_CIRCLE**3, R * W_CIRCLE**3]),
        np.array([R * W_CIRCLE**4, R * W_CIRCLE**4]),
    ),
    "lemniscate_tangent": (
        lambda: Lemniscate([0.0, 0.1], A, T_LEMNISCATE, phase=0.2),
        (0.0, 2 * T_LEMNISCATE),
        # x^(n) = a ω^n sin(θ + nπ/2), y^(n) = (a/2)(2ω)^n sin(2θ + nπ/2), φ^(n) = ω^n g^(n).
        np.array([A * W_LEMNISCATE**3, 4 * A * W_LEMNISCATE**3, _G3_MAX * W_LEMNISCATE**3]),
        np.array([A * W_LEMNISCATE**4, 8 * A * W_LEMNISCATE**4, _G4_MAX * W_LEMNISCATE**4]),
    ),
    "lemniscate_xy": (
        lambda: Lemniscate([0.0, 0.0], A, T_LEMNISCATE, dim=2),
        (0.0, T_LEMNISCATE),
        np.array([A * W_LEMNISCATE**3, 4 * A * W_LEMNISCATE**3]),
        np.array([A * W_LEMNISCATE**4, 8 * A * W_LEMNISCATE**4]),
    ),
    "point_to_point": (
        lambda: PointToPoint(R0, R1, T_MOVE, t0=0.2),
        (0.2, 0.2 + T_MOVE),
        *_PointToPointBounds(),
    ),
    "waypoints": (
        lambda: Waypoints(WAYPOINT_TIMES, WAYPOINTS),
        (WAYPOINT_TIMES[0], WAYPOINT_TIMES[-1]),
        *_WaypointBounds(),
    ),
    "constant": (lambda: Constant([0.2, 0.1, 0.5]), (0.0, 5.0), np.zeros(3), np.zeros(3)),
}


def _SampleTimes(span, n=40, avoid=()):
    """n random times in span, at least 2h inside it and at least 2h from each of `avoid`."""
    rng = np.random.default_rng(RNG_SEED)
    lo, hi = span[0] + 2 * H, span[1] - 2 * H
    times = []
    while len(times) < n:
        t = rng.uniform(lo, hi)
        if all(abs(t - k) > 2 * H for k in avoid):
            times.append(t)
    return times


def _Tolerance(bound_next_derivative):
    return 1.5 * H**2 / 6.0 * bound_next_derivative + 1e-9


@pytest.mark.parametrize("name", CASES)
def test_derivatives_are_consistent(name):
    make, span, m3, m4 = CASES[name]
    traj = make()
    knots = WAYPOINT_TIMES if name == "waypoints" else ()
    for t in _SampleTimes(span, avoid=knots):
        r, rd, rdd = EvalDesired(traj, t)
        r_plus, rd_plus, _ = EvalDesired(traj, t + H)
        r_minus, rd_minus, _ = EvalDesired(traj, t - H)
        np.testing.assert_array_less(np.abs((r_plus - r_minus) / (2 * H) - rd), _Tolerance(m3))
        np.testing.assert_array_less(np.abs((rd_plus - rd_minus) / (2 * H) - rdd), _Tolerance(m4))


@pytest.mark.parametrize(
    "name", ["circle_tangent", "lemniscate_tangent", "point_to_point", "waypoints"]
)
def test_third_derivative_is_consistent(name):
    # Orders above 2 come from a separate code path (_HigherInside): check r⃛ against D_h r̈.
    make, span, _, _ = CASES[name]
    traj = make()
    knots = WAYPOINT_TIMES if name == "waypoints" else ()
    # D_h r̈ − r⃛ ≈ h²/6 · r^(5): bounds on |r^(5)| in closed form as in CASES (the cubic
    # spline's is 0 inside the segments).
    w_c, w_l = W_CIRCLE, W_LEMNISCATE
    m5 = {
        "circle_tangent": np.array([R * w_c**5, R * w_c**5, 0.0]),
        "lemniscate_tangent": np.array([A * w_l**5, 16 * A * w_l**5, _G5_MAX * w_l**5]),
        "point_to_point": 720.0 * np.abs(R1 - R0) / T_MOVE**5,
        "waypoints": np.zeros(3),
    }[name]
    for t in _SampleTimes(span, n=10, avoid=knots):
        fd = (traj.EvalDerivative(t + H, 2) - traj.EvalDerivative(t - H, 2))[:, 0] / (2 * H)
        np.testing.assert_array_less(np.abs(fd - traj.EvalDerivative(t, 3)[:, 0]), _Tolerance(m5))


def test_lemniscate_yaw_matches_symbolic_derivatives():
    traj = Lemniscate([0.0, 0.0], A, T_LEMNISCATE, phase=0.2)
    for t in np.linspace(0.0, 2 * T_LEMNISCATE, 37):
        theta = 0.2 + W_LEMNISCATE * t
        r, rd, rdd = EvalDesired(traj, t)
        assert r[2] == pytest.approx(_G(theta, 0), abs=1e-12)
        assert rd[2] == pytest.approx(W_LEMNISCATE * _G(theta, 1), abs=1e-12)
        assert rdd[2] == pytest.approx(W_LEMNISCATE**2 * _G(theta, 2), abs=1e-12)


def test_circle_closed_form_values():
    cx, cy = 0.1, -0.2
    traj = Circle([cx, cy], R, T_CIRCLE)
    r, rd, rdd = EvalDesired(traj, 0.0)
    np.testing.assert_allclose(r, [cx + R, cy, math.pi / 2], atol=1e-15)
    np.testing.assert_allclose(rd, [0.0, R * W_CIRCLE, W_CIRCLE], atol=1e-15)
    np.testing.assert_allclose(rdd, [-R * W_CIRCLE**2, 0.0, 0.0], atol=1e-15)
    r, rd, rdd = EvalDesired(traj, T_CIRCLE / 4)
    np.testing.assert_allclose(r, [cx, cy + R, math.pi], atol=1e-15)
    np.testing.assert_allclose(rd, [-R * W_CIRCLE, 0.0, W_CIRCLE], atol=1e-15)
    np.testing.assert_allclose(rdd, [0.0, -R * W_CIRCLE**2, 0.0], atol=1e-15)
    # Options: a later start with a phase, a constant or fixed yaw, only (x, y).
    shifted = Circle([cx, cy], R, T_CIRCLE, phase=math.pi / 2, t0=3.0)
    np.testing.assert_allclose(EvalDesired(shifted, 3.0)[0], [cx, cy + R, math.pi], atol=1e-15)
    constant = Circle([cx, cy], R, T_CIRCLE, heading="constant")
    for t in (0.0, 0.7, 5.0):
        r, rd, rdd = EvalDesired(constant, t)
        assert (r[2], rd[2], rdd[2]) == (math.pi / 2, 0.0, 0.0)
    assert EvalDesired(Circle([cx, cy], R, T_CIRCLE, heading=-0.25), 1.0)[0][2] == -0.25
    xy = EvalDesired(Circle([cx, cy], R, T_CIRCLE, dim=2), T_CIRCLE / 4)
    assert [v.shape for v in xy] == [(2,), (2,), (2,)]
    np.testing.assert_allclose(xy[0], [cx, cy + R], atol=1e-15)


def test_circle_heading_is_continuous_tangent_over_several_periods():
    traj = Circle([0.0, 0.0], R, T_CIRCLE, phase=-2.0)
    dt = T_CIRCLE / 200
    times = np.arange(0.0, 5 * T_CIRCLE + dt / 2, dt)
    samples = [EvalDesired(traj, t) for t in times]
    yaw = np.array([r[2] for r, _, _ in samples])
    # Exactly linear: each step turns by ω dt, never by 2π; five periods add 10π.
    np.testing.assert_allclose(np.diff(yaw), W_CIRCLE * dt, rtol=1e-9)
    assert yaw[-1] - yaw[0] == pytest.approx(10 * math.pi, rel=1e-12)
    # Tangent: (cos φ, sin φ) is the direction of (ẋ, ẏ).
    for r, rd, _ in samples:
        np.testing.assert_allclose(
            [math.cos(r[2]), math.sin(r[2])], rd[:2] / np.hypot(rd[0], rd[1]), atol=1e-12
        )


def test_lemniscate_crossing_extremes_and_heading():
    cx, cy = 0.05, -0.1
    w = W_LEMNISCATE
    traj = Lemniscate([cx, cy], A, T_LEMNISCATE, t0=1.0)
    # Crosses its centre at θ = 0 (up-right) and θ = π (up-left).
    r, rd, rdd = EvalDesired(traj, 1.0)
    np.testing.assert_allclose(r, [cx, cy, math.pi / 4], atol=1e-15)
    np.testing.assert_allclose(rd, [A * w, A * w, 0.0], atol=1e-15)
    # An inflection: φ̇ = 0 but φ̈ = ω² (u v'' − v u'') / (u² + v²) = −1.5 ω² (u = v = 1).
    np.testing.assert_allclose(rdd, [0.0, 0.0, -1.5 * w**2], atol=1e-14)
    r, rd, _ = EvalDesired(traj, 1.0 + T_LEMNISCATE / 2)
    np.testing.assert_allclose(r, [cx, cy, -5 * math.pi / 4], atol=1e-15)
    np.testing.assert_allclose(rd, [-A * w, A * w, 0.0], atol=1e-15)
    # Right and left extremes at θ = π/2, 3π/2: both crossed heading straight down (−π/2),
    # turning clockwise on the right lobe and counter-clockwise on the left.
    r, rd, _ = EvalDesired(traj, 1.0 + T_LEMNISCATE / 4)
    np.testing.assert_allclose(r, [cx + A, cy, -math.pi / 2], atol=1e-15)
    np.testing.assert_allclose(rd, [0.0, -A * w, -w], atol=1e-15)
    r, rd, _ = EvalDesired(traj, 1.0 + 3 * T_LEMNISCATE / 4)
    np.testing.assert_allclose(r, [cx - A, cy, -math.pi / 2], atol=1e-15)
    np.testing.assert_allclose(rd, [0.0, -A * w, w], atol=1e-15)
    # Continuous, tangent and bounded in [−5π/4, π/4] over several periods.
    dt = T_LEMNISCATE / 1000
    samples = [EvalDesired(traj, t) for t in np.arange(1.0, 1.0 + 4 * T_LEMNISCATE, dt)]
    yaw = np.array([r[2] for r, _, _ in samples])
    max_rate = max(abs(rd[2]) for _, rd, _ in samples)
    assert np.max(np.abs(np.diff(yaw))) <= 1.01 * max_rate * dt < 0.05
    assert yaw.min() >= -5 * math.pi / 4 - 1e-12 and yaw.max() <= math.pi / 4 + 1e-12
    for r, rd, _ in samples:
        np.testing.assert_allclose(
            [math.cos(r[2]), math.sin(r[2])], rd[:2] / np.hypot(rd[0], rd[1]), atol=1e-12
        )
    # "constant" holds the initial tangent.
    constant = Lemniscate([cx, cy], A, T_LEMNISCATE, heading="constant")
    assert EvalDesired(constant, 0.9)[0][2] == pytest.approx(math.pi / 4, abs=1e-15)


def test_point_to_point_ends_and_midpoint():
    t0 = 0.2
    traj = PointToPoint(R0, R1, T_MOVE, t0=t0)
    assert (traj.start_time(), traj.end_time(), traj.rows()) == (t0, t0 + T_MOVE, 3)
    r, rd, rdd = EvalDesired(traj, t0)
    np.testing.assert_allclose(r, R0, atol=1e-15)
    np.testing.assert_allclose(rd, 0.0, atol=1e-15)
    np.testing.assert_allclose(rdd, 0.0, atol=1e-15)
    r, rd, rdd = EvalDesired(traj, t0 + T_MOVE / 2)
    np.testing.assert_allclose(r, (R0 + R1) / 2, atol=1e-15)
    np.testing.assert_allclose(rd, 1.875 * (R1 - R0) / T_MOVE, atol=1e-14)  # Peak speed.
    np.testing.assert_allclose(rdd, 0.0, atol=1e-14)
    r, rd, rdd = EvalDesired(traj, t0 + T_MOVE)
    np.testing.assert_allclose(r, R1, atol=1e-15)
    np.testing.assert_allclose(rd, 0.0, atol=1e-15)
    np.testing.assert_allclose(rdd, 0.0, atol=1e-14)
    # Any dimension, scalars included.
    scalar = PointToPoint(1.0, 2.0, 1.0)
    assert [v.tolist() for v in EvalDesired(scalar, 0.5)] == [[1.5], [1.875], [0.0]]


def test_waypoints_pass_through_points_with_continuous_derivatives():
    traj = Waypoints(WAYPOINT_TIMES, WAYPOINTS)
    for t, point in zip(WAYPOINT_TIMES, WAYPOINTS):
        np.testing.assert_allclose(EvalDesired(traj, t)[0], point, atol=1e-14)
    for t in (WAYPOINT_TIMES[0], WAYPOINT_TIMES[-1]):
        np.testing.assert_allclose(EvalDesired(traj, t)[1], 0.0, atol=1e-14)  # At rest.
    # At interior knots, left and right limits of r, ṙ, r̈ agree (to δ times the next
    # derivative's bound), while r⃛ really jumps (so the check could see a jump).
    dense = [EvalDesired(traj, t) for t in np.linspace(0.0, WAYPOINT_TIMES[-1], 301)]
    bounds = [1.1 * np.max(np.abs([v[n] for v in dense])) for n in (1, 2)]
    bounds.append(np.max(_WaypointBounds()[0]))  # |r⃛|, exact per segment.
    delta = 1e-8
    for t in WAYPOINT_TIMES[1:-1]:
        left = [traj.EvalDerivative(t - delta, n)[:, 0] for n in range(4)]
        right = [traj.EvalDerivative(t + delta, n)[:, 0] for n in range(4)]
        for n in range(3):
            bound = 2 * delta * bounds[n] + 1e-12
            np.testing.assert_array_less(np.abs(left[n] - right[n]), bound)
        assert np.max(np.abs(left[3] - right[3])) > 1e-3
    # One coordinate: a 1-D array of points.
    line = Waypoints([0.0, 1.0, 2.0], [0.0, 1.0, 0.5])
    assert line.rows() == 1 and EvalDesired(line, 1.0)[0].tolist() == [1.0]


def test_constant():
    traj = Constant([0.2, 0.1, 0.5], t0=1.0, duration=2.0)
    for t in (1.0, 2.0, 3.0):
        r, rd, rdd = EvalDesired(traj, t)
        assert (r.tolist(), rd.tolist(), rdd.tolist()) == ([0.2, 0.1, 0.5], [0.0] * 3, [0.0] * 3)
    assert Constant([1.0]).end_time() == math.inf


@pytest.mark.parametrize("name", CASES)
def test_eval_desired_agrees_with_drake_trajectory_interface(name):
    make, span, _, _ = CASES[name]
    traj = make()
    assert isinstance(traj, DesiredTrajectory) and traj.cols() == 1
    first, second = traj.MakeDerivative(1), traj.MakeDerivative(2)
    for t in _SampleTimes(span, n=5):
        r, rd, rdd = EvalDesired(traj, t)
        for got in (r, rd, rdd):
            assert got.dtype == np.float64 and got.shape == (traj.rows(),)
        # The C++ round trip (pydrake's trampoline) gives the same numbers.
        np.testing.assert_allclose(traj.value(t)[:, 0], r, rtol=0, atol=1e-15)
        np.testing.assert_allclose(traj.EvalDerivative(t, 1)[:, 0], rd, rtol=0, atol=1e-15)
        np.testing.assert_allclose(traj.EvalDerivative(t, 2)[:, 0], rdd, rtol=0, atol=1e-15)
        np.testing.assert_allclose(first.value(t)[:, 0], rd, rtol=0, atol=1e-15)
        np.testing.assert_allclose(second.value(t)[:, 0], rdd, rtol=0, atol=1e-15)
        np.testing.assert_allclose(first.EvalDerivative(t, 1)[:, 0], rdd, rtol=0, atol=1e-15)
        # EvalDesired on a Drake-made derivative takes the generic path.
        np.testing.assert_allclose(EvalDesired(first, t)[0], rd, rtol=0, atol=1e-15)
    # Clones and copies are independent, equal trajectories.
    for clone in (traj.Clone(), copy.copy(traj), copy.deepcopy(traj)):
        assert type(clone) is type(traj) and clone is not traj
        np.testing.assert_array_equal(clone.value(span[0]), traj.value(span[0]))


@pytest.mark.parametrize("name", ["circle_tangent", "point_to_point", "waypoints"])
def test_trajectory_source_in_a_simulated_diagram(name):
    make, span, _, _ = CASES[name]
    traj = make()
    builder = DiagramBuilder()
    source = builder.AddSystem(TrajectorySource(traj, output_derivative_order=2))
    simulator = Simulator(builder.Build())
    del traj  # The source owns a clone.
    t = 0.5 * (span[0] + span[1])
    simulator.get_mutable_context().SetTime(span[0])
    simulator.AdvanceTo(t)
    output = source.get_output_port().Eval(source.GetMyContextFromRoot(simulator.get_context()))
    np.testing.assert_allclose(output, np.concatenate(EvalDesired(make(), t)), atol=1e-15)


def test_eval_desired_on_a_piecewise_polynomial():
    pp = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(
        WAYPOINT_TIMES, WAYPOINTS.T, np.zeros(3), np.zeros(3)
    )
    wrapped = Waypoints(WAYPOINT_TIMES, WAYPOINTS)
    for t in (0.0, 0.33, 1.5, 3.0):
        for got, want in zip(EvalDesired(pp, t), EvalDesired(wrapped, t)):
            assert got.shape == (3,)
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match=r"t = 3\.5 s is outside the span \[0\.0, 3\.0\] s"):
        EvalDesired(pp, 3.5)  # Drake itself would clamp to t = 3.
    with pytest.raises(ValueError, match="nan"):
        EvalDesired(pp, float("nan"))
    with pytest.raises(ValueError, match="column"):
        EvalDesired(PiecewisePolynomial.FirstOrderHold([0.0, 1.0], [np.eye(2), np.eye(2)]), 0.5)
    with pytest.raises(TypeError, match="Trajectory"):
        EvalDesired(np.zeros(3), 0.0)


def test_out_of_span_is_an_error_unless_held():
    traj = Circle([0.0, 0.0], R, T_CIRCLE, t0=1.0, duration=4.0)
    span = r"span \[1\.0, 5\.0\] s"
    with pytest.raises(ValueError, match=r"Circle\(.*t = 5\.5 s is outside .*" + span):
        EvalDesired(traj, 5.5)
    with pytest.raises(ValueError, match=r"t = 0\.0 s is outside .*" + span):
        EvalDesired(traj, 0.0)
    with pytest.raises(ValueError, match=span):
        traj.value(5.5)  # The Drake interface checks too.
    with pytest.raises(ValueError, match="nan"):
        EvalDesired(traj, float("nan"))
    with pytest.raises(ValueError, match="nan"):
        traj.EvalDerivative(float("nan"), 1)
    # Rounding of the end time is not an error.
    EvalDesired(traj, 5.0 * (1 + 1e-13))
    # hold=True: the start value before, the final value after, at rest.
    held = PointToPoint(R0, R1, T_MOVE, t0=1.0, hold=True)
    assert held.hold
    for t, value in ((0.0, R0), (1.0 + T_MOVE + 10.0, R1)):
        r, rd, rdd = EvalDesired(held, t)
        np.testing.assert_allclose(r, value, atol=1e-15)
        assert not rd.any() and not rdd.any()
        np.testing.assert_allclose(held.value(t)[:, 0], value, atol=1e-15)
        assert not held.EvalDerivative(t, 1).any()
        assert not held.MakeDerivative(1).value(t).any()
    with pytest.raises(ValueError, match="outside"):
        EvalDesired(PointToPoint(R0, R1, T_MOVE), T_MOVE + 0.1)


def test_lemniscate_higher_yaw_derivatives_match_symbolic():
    # Orders >= 3 use the Leibniz recursion, not the hand-written order-2 formulas.
    traj = Lemniscate([0.0, 0.0], A, T_LEMNISCATE, phase=0.2)
    for t in np.linspace(0.0, T_LEMNISCATE, 17):
        theta = 0.2 + W_LEMNISCATE * t
        for n in (3, 4):
            assert traj.EvalDerivative(t, n)[2, 0] == pytest.approx(
                W_LEMNISCATE**n * _G(theta, n), rel=1e-10, abs=1e-10
            )
    xy = Lemniscate([0.0, 0.0], A, T_LEMNISCATE, dim=2)
    np.testing.assert_allclose(
        xy.EvalDerivative(0.0, 3)[:, 0], [-A * W_LEMNISCATE**3, -4 * A * W_LEMNISCATE**3]
    )


_INF, _NAN = float("inf"), float("nan")


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: Circle([0, 0], 0.0, 1.0), r"radius must be > 0 \(m\); got 0\.0"),
        (lambda: Circle([0, 0], -0.3, 1.0), "radius must be > 0"),
        (lambda: Circle([0, 0], 0.3, 0.0), r"period must be > 0 \(s\)"),
        (lambda: Circle([0, 0], 0.3, -2.0), "period must be > 0"),
        (lambda: Circle([0, 0], _NAN, 1.0), "radius must be finite"),
        (lambda: Circle([0, 0], 0.3, _INF), "period must be finite"),
        (lambda: Circle([0, _NAN], 0.3, 1.0), "center .* must be finite"),
        (lambda: Circle([0, 0, 0], 0.3, 1.0),
         r"center .* must have shape \(2,\); got shape \(3,\)"),
        (lambda: Circle([0, 0], 0.3, 1.0, duration=0.0), "duration must be > 0"),
        (lambda: Circle([0, 0], 0.3, 1.0, duration=_NAN), "duration must be finite"),
        (lambda: Circle([0, 0], 0.3, 1.0, t0=_INF), "t0 must be finite"),
        (lambda: Circle([0, 0], 0.3, 1.0, phase=_NAN), "phase must be finite"),
        (lambda: Circle([0, 0], 0.3, 1.0, dim=4), "dim must be 2 .* or 3 .*; got 4"),
        (lambda: Circle([0, 0], 0.3, 1.0, heading="north"), "heading must be 'tangent'"),
        (lambda: Circle([0, 0], 0.3, 1.0, heading=_NAN), "heading must be finite"),
        (lambda: Circle([0, 0], 0.3, 1.0, heading=0.5, dim=2), "needs dim=3"),
        (lambda: Circle([0, 0], 0.3, 1.0, heading="constant", dim=2), "needs dim=3"),
        (lambda: Circle("centre", 0.3, 1.0), "center .* must be a vector of 2 real numbers"),
        (lambda: Lemniscate([0, 0], 0.0, 1.0), r"a must be > 0 \(m\)"),
        (lambda: Lemniscate([0, 0], 0.3, -1.0), "period must be > 0"),
        (lambda: Lemniscate([0, 0], 0.3, 1.0, dim=1), "dim must be"),
        (lambda: PointToPoint([0, 0], [1, 1], 0.0), "duration must be > 0"),
        (lambda: PointToPoint([0, 0], [1, 1], -1.0), "duration must be > 0"),
        (lambda: PointToPoint([0, 0], [1, 1, 1], 1.0), "same dimension; got 2 and 3"),
        (lambda: PointToPoint([0, _INF], [1, 1], 1.0), "r0 must be finite"),
        (lambda: PointToPoint([], [], 1.0), "r0 must be a non-empty vector"),
        (lambda: PointToPoint(np.zeros((2, 2)), np.ones((2, 2)), 1.0), r"shape \(2, 2\)"),
        (lambda: Waypoints([0.0, 1.0, 1.0], np.zeros((3, 2))), r"strictly increasing.*\[1\]"),
        (lambda: Waypoints([0.0, 2.0, 1.0], np.zeros((3, 2))), "strictly increasing"),
        (lambda: Waypoints([0.0], np.zeros((1, 2))), "at least 2 times"),
        (lambda: Waypoints([0.0, _NAN], np.zeros((2, 2))), "times must be finite"),
        (lambda: Waypoints([0.0, 1.0, 2.0], np.zeros((2, 3))), r"\(3, p\).*got shape \(2, 3\)"),
        (lambda: Waypoints([0.0, 1.0], np.zeros((3, 2))), r"pass points\.T"),
        (lambda: Waypoints([0.0, 1.0], [[0, 0], [1, _NAN]]), "points must be finite"),
        (lambda: Waypoints([0.0, 1.0], [[0, 0], [1]]), "points must be an"),
        (lambda: Constant([0.0, _NAN]), "r must be finite"),
        (lambda: Constant([1.0], duration=-1.0), "duration must be > 0"),
    ],
)
def test_invalid_input_is_a_value_error_naming_it(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize("t", ["soon", None, float("nan")])
def test_a_time_that_is_no_number_is_refused_by_name(t):
    """The closed forms' fast paths and EvalDesired on any Drake trajectory: a time that is not
    a real number is a ValueError naming the trajectory and the value, not a TypeError from a
    comparison."""
    from pydrake.trajectories import PiecewisePolynomial

    from mm_drake.trajectories import Circle, EvalDesired, PoseCircle

    circle = Circle([0.0, 0.0], 1.0, 20.0, duration=5.0)
    pose = PoseCircle([0.0, 0.0, 0.5], 0.3, 10.0, duration=5.0)
    drake = PiecewisePolynomial.FirstOrderHold([0.0, 1.0], np.zeros((3, 2)))
    message = ("time t = nan is not a number" if isinstance(t, float) else
               r"time must be a real number \(s\); got " + re.escape(repr(t)))
    for call, owner in ((lambda: circle.EvalStacked(t), "Circle"),
                        (lambda: pose.EvalStacked(t), "PoseCircle"),
                        (lambda: EvalDesired(circle, t), "Circle"),
                        (lambda: EvalDesired(drake, t), "EvalDesired")):
        with pytest.raises(ValueError, match=message) as err:
            call()
        assert owner in str(err.value)
