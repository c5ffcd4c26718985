"""The teleoperated target's reference filter (mm_drake.reference_filter): its closed form
against Drake's integrator, its rates against AutoDiffXd, SO(3) (continuity at every change of
the target, geodesic from rest), the live-append contract (values up to a change never move),
the replay (the same targets from a file give the same bits), the scenario kind, bad input."""

import math

import numpy as np
import pytest
from pydrake.autodiffutils import AutoDiffXd
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LinearSystem

from mm_drake.kinematics.scalar import AUTODIFF, FLOAT
from mm_drake.kinematics.so3 import ExpSO3, LogSO3
from mm_drake.reference_filter import FilteredTargets, FilterRows, SettlingTime
from mm_drake.scenarios.scenario import LoadScenario, Scenario

W = 3.0  # rad/s
START = [0.5, 0.2, 0.8, 0.3, -0.2, 1.0]
TARGETS = [(0.1, [0.7, 0.1, 0.9, 0.0, 0.5, 0.4]), (0.7, [0.6, 0.3, 0.7, 1.0, 1.5, -0.4]),
           (1.5, [0.4, 0.35, 0.75, -2.0, 0.3, 1.9]), (2.2, [0.45, 0.3, 0.8, 2.5, -1.0, 0.2])]


def _Pose6():
    traj = FilteredTargets(START, W, rotation_rows=(3, 4, 5))
    for t, u in TARGETS:
        assert traj.SetTarget(t, u)
    return traj


def _R(log):
    return np.array(ExpSO3(list(log), FLOAT)).reshape(3, 3)


def test_linear_rows_are_the_filter_ode_integrated_by_drake():
    # ë + 2ω ė + ω² e = 0 with e = r − u: x = (r, ṙ), ẋ = A x + B u, integrated by Drake's
    # RK3 at 1e-12 segment by segment with the target held: the closed form to 1e-9.
    p = 2
    A = np.block([[np.zeros((p, p)), np.eye(p)], [-W * W * np.eye(p), -2 * W * np.eye(p)]])
    B = np.vstack([np.zeros((p, p)), W * W * np.eye(p)])
    builder = DiagramBuilder()
    system = builder.AddSystem(LinearSystem(A, B, np.eye(2 * p), np.zeros((2 * p, p))))
    builder.ExportInput(system.get_input_port())
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = simulator.get_mutable_context()
    start = [0.2, -0.4]
    context.SetContinuousState(np.r_[start, 0.0, 0.0])
    ig = simulator.get_mutable_integrator()
    ig.set_target_accuracy(1e-12)
    ig.set_maximum_step_size(1e-3)
    steps = [(0.0, [1.0, -1.0]), (0.4, [0.3, 0.5]), (0.45, [0.3, 0.5 + 1e-3]), (1.3, [-2.0, 0.0])]
    traj = FilteredTargets(start, W, times=[t for t, _ in steps],
                           targets=[u for _, u in steps])
    worst = 0.0
    for j, (t, u) in enumerate(steps):
        diagram.get_input_port().FixValue(context, np.array(u))
        end = steps[j + 1][0] if j + 1 < len(steps) else 3.0
        for t_k in np.linspace(t, end, 7)[1:]:
            simulator.AdvanceTo(t_k)
            r, rdot, rddot = (v[:, 0] for v in (traj.value(t_k), traj.EvalDerivative(t_k, 1),
                                                traj.EvalDerivative(t_k, 2)))
            x = context.get_continuous_state_vector().CopyToVector()
            worst = max(worst, np.abs(x - np.r_[r, rdot]).max(),
                        np.abs(A[p:] @ x + B[p:] @ np.array(u) - rddot).max())
    assert worst < 1e-9, worst


def test_rates_are_the_derivatives_of_the_rows_by_autodiff():
    # Inside every segment, d/dτ of the closed form (AutoDiffXd through the one generic
    # implementation): ṙ for the position rows, r̈ for every rate row, and Ṙ_d R_dᵀ = [ω_d]×.
    traj = _Pose6()
    worst = {"position": 0.0, "rate": 0.0, "omega": 0.0}
    for j in range(len(traj.times)):
        for tau in (0.0, 0.013, 0.21, 1.7):
            chart, u = traj._charts[j], traj._targets[j]
            out = FilterRows(chart, u, W, AutoDiffXd(tau, [1.0]), (3, 4, 5), AUTODIFF)
            r, rd, rdd, R = out[:6], out[6:12], out[12:18], out[18:27]
            worst["position"] = max(worst["position"], max(
                abs(r[i].derivatives()[0] - rd[i].value()) for i in range(3)))
            worst["rate"] = max(worst["rate"], max(
                abs(rd[i].derivatives()[0] - rdd[i].value()) for i in range(6)))
            Rv = np.array([x.value() for x in R]).reshape(3, 3)
            Rdot = np.array([x.derivatives()[0] for x in R]).reshape(3, 3)
            S = Rdot @ Rv.T
            omega = np.array([S[2, 1], S[0, 2], S[1, 0]])
            worst["omega"] = max(worst["omega"], np.abs(S + S.T).max(), np.abs(
                omega - [x.value() for x in rd[3:]]).max())
            # The float path (generated, compiled where a compiler is found) is the generic
            # implementation to round-off.
            generated = traj._rows_fn(chart, u, (W,), (tau,))
            generic = FilterRows(chart, u, W, tau, (3, 4, 5), FLOAT)
            assert np.abs(np.array(generated) - generic).max() < 1e-13
    assert max(worst.values()) < 1e-12, worst


def test_reference_is_continuous_where_the_target_changes():
    # R_d and ω_d (and p_d, ṗ_d) are continuous at each change; r̈_d steps by ω² times the
    # target's step on the position rows.
    traj = _Pose6()
    for T, u in TARGETS:
        before = traj._eval3(T)  # the old segment at T: (T_j, T_j+1]
        after = traj._rows_fn(traj._charts[traj.times.index(T)], u, (W,), (0.0,))
        after = (np.array(after[:6]), np.array(after[6:12]), np.array(after[12:18]))
        assert np.abs(before[0][:3] - after[0][:3]).max() < 1e-15
        assert np.abs(_R(before[0][3:]) - _R(after[0][3:])).max() < 1e-14
        assert np.abs(before[1] - after[1]).max() < 1e-13
        previous = traj.Target(T)
        step = np.array(u[:3]) - np.array(previous[:3])
        assert np.allclose(after[2][:3] - before[2][:3], W * W * step, atol=1e-12)


def test_from_rest_a_step_is_followed_without_overshoot_and_turns_about_one_axis():
    start = [0.0, 0.0, 0.0, 0.4, -0.3, 0.2]
    target = [0.3, -0.1, 0.2, -1.2, 2.0, 0.9]
    traj = FilteredTargets(start, W, rotation_rows=(3, 4, 5))
    traj.SetTarget(0.0, target)
    R_u = _R(target[3:])
    xi0 = np.array(LogSO3((_R(start[3:]) @ R_u.T).reshape(9).tolist(), FLOAT))
    for t in np.linspace(0.0, 4.0, 41):
        r = traj.value(t)[:, 0]
        s = (1.0 + W * t) * math.exp(-W * t)  # |e(t)| / |e0|, no overshoot
        assert np.abs(r[:3] - (np.array(target[:3]) + s * (np.array(start[:3]) -
                                                           np.array(target[:3])))).max() < 1e-14
        xi = np.array(LogSO3((_R(r[3:]) @ R_u.T).reshape(9).tolist(), FLOAT))
        assert np.linalg.norm(xi - s * xi0) < 1e-13  # along ξ0: a geodesic to R_u
    settle = SettlingTime(W, 0.01)
    assert (1 + W * settle) * math.exp(-W * settle) == pytest.approx(0.01, rel=1e-12)
    assert settle * W == pytest.approx(6.638352067993813, rel=1e-12)


def test_values_up_to_a_change_never_move_and_the_replay_is_bitwise():
    # The live contract: SetTarget(T, u) leaves every value at t <= T as it was (a simulation
    # may have read them), and the same targets given at construction (a scenario file's)
    # give the same bits everywhere.
    live = FilteredTargets(START, W, rotation_rows=(3, 4, 5))
    samples = np.linspace(0.0, 3.0, 301)
    seen = {}
    for T, u in TARGETS:
        for t in samples[samples <= T]:
            seen.setdefault(float(t), np.concatenate(live._eval3(float(t))))
        live.SetTarget(T, u)
        for t, value in seen.items():
            assert np.array_equal(np.concatenate(live._eval3(t)), value), (T, t)
    loaded = FilteredTargets(START, W, rotation_rows=(3, 4, 5), **{
        k: live.AsDict()[k] for k in ("times", "targets")})
    for t in samples:
        assert np.array_equal(np.concatenate(live._eval3(t)), np.concatenate(loaded._eval3(t)))
    # The same target again changes nothing; one at the last change's time replaces it.
    assert not live.SetTarget(2.5, TARGETS[-1][1])
    assert live.times == [0.0] + [t for t, _ in TARGETS]
    other = [0.5, 0.3, 0.8, 2.4, -1.1, 0.3]
    assert live.SetTarget(2.2, other)
    assert live.times[-1] == 2.2 and live.targets[-1] == other
    rebuilt = FilteredTargets(START, W, rotation_rows=(3, 4, 5), times=live.times,
                              targets=live.targets)
    assert np.array_equal(np.concatenate(live._eval3(2.9)), np.concatenate(rebuilt._eval3(2.9)))
    clone = live.Clone()
    live.SetTarget(2.8, START)
    assert clone.times[-1] == 2.2  # a clone does not share the live lists
    with pytest.raises(ValueError, match="precedes the last change"):
        live.SetTarget(1.0, START)


def test_higher_derivatives_of_the_linear_rows_by_autodiff():
    traj = FilteredTargets([0.1, 0.4], W, times=[0.0, 0.3], targets=[[1.0, 0.0], [0.2, 0.5]])
    chart, u = traj._charts[1], traj._targets[1]
    for tau in (0.05, 0.8):
        out = FilterRows(chart, u, W, AutoDiffXd(tau, [1.0]), (), AUTODIFF)
        third = [out[4 + i].derivatives()[0] for i in range(2)]
        assert np.abs(traj.EvalDerivative(0.3 + tau, 3)[:, 0] - third).max() < 1e-12
    with pytest.raises(ValueError, match="order 3"):
        _Pose6().EvalDerivative(0.5, 3)


def test_a_scenario_replays_filtered_targets(tmp_path, tiago):
    traj = FilteredTargets(START, W, rotation_rows=(3, 4, 5))
    for t, u in TARGETS:
        traj.SetTarget(t, u)
    scenario = Scenario(robot="tiago", trajectory=traj.AsDict(), duration=3.0)
    for suffix in ("yaml", "toml"):
        path = scenario.Save(tmp_path / f"s.{suffix}")
        loaded = LoadScenario(path)
        assert loaded == scenario
        made = loaded.MakeTrajectory(tiago.model)
        assert made.end_time() == 3.0
        for t in np.linspace(0.0, 3.0, 31):
            assert np.array_equal(np.concatenate(made._eval3(t)), np.concatenate(traj._eval3(t)))
    # The closed loop refuses a reference whose SO(3) rows are not the task's.
    flat = FilteredTargets(START, W)
    from mm_drake.systems.closed_loop import BuildClosedLoop

    with pytest.raises(ValueError, match=r"rotation rows \[3, 4, 5\].*rotation_rows=\[3, 4, 5\]"):
        BuildClosedLoop(tiago, flat, 4.0, 4.0)


@pytest.mark.parametrize("kwargs, message", [
    (dict(start=[0.0, np.nan], frequency=W), "start must be finite"),
    (dict(start=[0.0, 1.0], frequency=0.0), "frequency must be > 0"),
    (dict(start=[0.0, 1.0], frequency=W, times=[0.0, 0.0], targets=[[0, 0], [1, 1]]),
     "strictly increasing"),
    (dict(start=[0.0, 1.0], frequency=W, times=[0.0, 1.0], targets=[[0, 0]]),
     r"2 rows of 2 values"),
    (dict(start=[0.0, 1.0], frequency=W, times=[0.0, 1.0], targets=[[0, 0], [1, "a"]]),
     r"targets\[1\]"),
    (dict(start=[0.0, 1.0], frequency=W, times=[0.0]), "times need their targets"),
    (dict(start=[0.0] * 6, frequency=W, rotation_rows=(2, 3, 4, 5)), "three consecutive"),
    (dict(start=[0.0] * 6, frequency=W, rotation_rows=(4, 5, 6)), "three consecutive"),
    (dict(start=[0.0, 1.0], frequency=W, times=[0.0, 2.0], targets=[[0, 0], [1, 1]],
          duration=1.0), "after the end"),
])
def test_bad_input_is_refused(kwargs, message):
    start = kwargs.pop("start")
    with pytest.raises(ValueError, match=message):
        FilteredTargets(start, **kwargs)


def test_bad_targets_are_refused():
    traj = FilteredTargets([0.0, 1.0], W, duration=2.0)
    with pytest.raises(ValueError, match=r"target must be finite"):
        traj.SetTarget(0.5, [0.0, np.inf])
    with pytest.raises(ValueError, match=r"target must have shape \(2,\)"):
        traj.SetTarget(0.5, [0.0, 1.0, 2.0])
    with pytest.raises(ValueError, match="after the end of the span"):
        traj.SetTarget(2.5, [0.0, 0.0])
