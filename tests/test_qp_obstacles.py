"""Obstacles (must show 5): TIAGo reaching over a cabinet keeps its distance in the ideal loop
(checked at every control step by a separate SceneGraph query) and, in the contact twin, no
contact force acts between the robot and the cabinet; the same run without the QP's distance
constraint drives the base into it (shown, so that the test can fail)."""

import warnings

import numpy as np
import pytest
from pydrake.math import RigidTransform

from mm_drake.contact.closed_loop import BuildContactClosedLoop, SimulateContact
from mm_drake.control.qp import QpOptions
from mm_drake.robots import Tiago
from mm_drake.scenarios.scenario import LoadScenario, Scenario
from mm_drake.scene import Box, DistanceQuery, Scene
from mm_drake.systems.closed_loop import BuildClosedLoop, Simulate
from mm_drake.trajectories import PosePointToPoint

D_MIN = QpOptions().minimum_distance
DURATION = 3.0
#: The cabinet (0.6 m tall) whose front face is 0.42 m ahead of the base's axle: the base's
#: front is 0.15 m from it at the start.
CABINET = Scene((Box("cabinet", size=(0.6, 1.0, 0.6), xyz=(0.72, 0.0, 0.3)),), name="cabinet")


@pytest.fixture(scope="module")
def reach():
    """TIAGo (wheel level) at rest, its tool to move 0.2 m forward and 0.15 m down over the
    cabinet: the minimum-norm law drives the base forward, into the cabinet."""
    robot = Tiago(wheel_level=True)
    n = robot.model.num_positions()
    q0 = np.zeros(n)
    q0[3:11] = (0.20, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0)
    X0 = robot.model.CalcEndEffectorPose(q0)
    X1 = RigidTransform(X0.rotation(), X0.translation() + [0.2, 0.0, -0.15])
    return robot, q0, PosePointToPoint(X0, X1, 2.5, hold=True)


def _Quiet(fn, *args, **kwargs):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return fn(*args, **kwargs)


@pytest.fixture(scope="module")
def ideal_runs(reach):
    robot, q0, trajectory = reach
    runs = {}
    for distances in (True, False):
        loop = BuildClosedLoop(robot, trajectory, 4.0, 4.0, controller="qp", scene=CABINET,
                               null_space="damping", desired_input="stacked",
                               qp=QpOptions(distances=distances))
        runs[distances] = (loop, _Quiet(Simulate, loop, DURATION, q0=q0, limits="ignore"))
    return runs


def _Distances(robot, records):
    """The smallest robot-cabinet distance at every control step, from a query of its own
    (its own plant and SceneGraph), independent of the controller's."""
    check = DistanceQuery(robot, CABINET, influence_distance=2.0)
    n = robot.model.num_positions()
    return np.array([check.Calc(x[:n], np.zeros(n)).distance.min() for x in records["x"]])


def test_the_qp_keeps_its_distance_at_every_control_step(reach, ideal_runs):
    robot, _, _ = reach
    loop, run = ideal_runs[True]
    d = _Distances(robot, run.controller_records)
    # The barrier keeps d >= d_min in continuous time; the 1 ms hold and the convex hull's
    # GJK distances (a few µm) cost a little: measured 0.04994 m.
    assert d.min() >= D_MIN - 1e-4, d.min()
    assert d.min() <= D_MIN + 1e-3  # it does go to the limit: the base is stopped there
    names = loop.controller.constraint_names
    active = run.controller_records["active"].any(axis=0)
    assert any(a for n, a in zip(names, active) if n.startswith("distance:"))
    assert np.all(run.controller_records["status"] == 0)  # nothing had to be relaxed
    # The closest pairs are recorded every step (slots: closest first).
    recorded = run.controller_records["distance"][:, 0]
    assert np.nanmin(recorded) >= D_MIN - 1e-4


def test_without_the_distance_constraint_the_base_hits_the_cabinet(reach, ideal_runs):
    robot, _, _ = reach
    _, run = ideal_runs[False]
    d = _Distances(robot, run.controller_records)
    assert d.min() < -0.02, d.min()  # 3 cm into it
    # That run reaches its target: the distance constraint is what held the other back.
    _, kept = ideal_runs[True]
    assert np.max(np.abs(run.posture_error[-1])) < 5e-3
    assert np.max(np.abs(kept.posture_error[-1])) > 0.01


def test_in_the_contact_twin_no_force_acts_between_robot_and_cabinet(reach):
    """The same runs on the contact twin, where the cabinet is real collision geometry."""
    robot, q0, trajectory = reach
    forces = {}
    for distances in (True, False):
        loop = BuildContactClosedLoop(robot, trajectory, 4.0, 4.0, controller="qp",
                                      scene=CABINET, null_space="damping",
                                      qp=QpOptions(distances=distances))
        run = _Quiet(SimulateContact, loop, DURATION, q0=q0)
        assert run.obstacle_force.shape == (round(DURATION / 1e-3) + 1, 3)
        forces[distances] = np.linalg.norm(run.obstacle_force, axis=1)
    assert forces[True].max() == 0.0
    assert forces[False].max() > 100.0  # measured 1.3 kN: the base pushes into it


def test_a_scenario_file_names_its_scene(reach, tmp_path):
    """The scene goes into a scenario as a file (relative to the scenario's folder); the
    scenario's QP keeps the distance as the Python-built one does."""
    robot, q0, _ = reach
    CABINET.Save(tmp_path / "cabinet.toml")
    X0 = robot.model.CalcEndEffectorPose(q0)
    scenario = Scenario(robot="tiago", robot_options={"wheel_level": True},
                        trajectory={"kind": "pose_point_to_point",
                                    "X0": (tuple(X0.translation()),
                                           tuple(map(tuple, X0.rotation().matrix()))),
                                    "X1": (tuple(X0.translation() + [0.2, 0.0, -0.15]),
                                           tuple(map(tuple, X0.rotation().matrix()))),
                                    "duration": 1.0, "hold": True},
                        Kp=4.0, Kd=4.0, null_space="damping", q0=tuple(q0), duration=1.5,
                        controller="qp", scene="cabinet.toml", limits="ignore")
    scenario.Save(tmp_path / "run.toml")
    loaded = LoadScenario(tmp_path / "run.toml")
    assert loaded.scene == str((tmp_path / "cabinet.toml").resolve())
    assert loaded.MakeScene() == CABINET
    run = _Quiet(loaded.Run)
    d = _Distances(robot, run.controller_records)
    assert d.min() >= D_MIN - 1e-4
    with pytest.raises(ValueError, match="for controller = 'qp'"):
        Scenario(scene="cabinet.toml")


def test_chosen_self_collision_pairs_keep_the_arm_off_the_base():
    """Self-collision pairs without a scene: TIAGo told to put its tool into its own base.
    Without the pairs the wrist goes 4 cm into the base's hull; with them every chosen pair
    keeps d >= d_min (checked by a query of its own)."""
    robot = Tiago()
    n = robot.model.num_positions()
    q0 = np.array((0.0, 0.0, 0.0, 0.20, 1.5, 0.0, -1.5, 1.5, 0.0, 0.0, 0.0))
    X0 = robot.model.CalcEndEffectorPose(q0)
    into_base = PosePointToPoint(X0, RigidTransform(X0.rotation(), [0.2, 0.0, 0.24]), 2.5,
                                 hold=True)
    pairs = tuple((link, "base_link") for link in ("arm_tool_link", "wrist_ft_link",
                                                    "arm_6_link", "arm_5_link"))
    check = DistanceQuery(robot, Scene(()), self_collision_pairs=pairs, influence_distance=2.0)
    closest = {}
    for chosen in ((), pairs):
        loop = BuildClosedLoop(robot, into_base, 4.0, 4.0, controller="qp",
                               null_space="damping", desired_input="stacked",
                               qp=QpOptions(self_collision_pairs=chosen))
        run = _Quiet(Simulate, loop, 3.5, q0=q0, limits="ignore")
        closest[bool(chosen)] = min(check.Calc(x[:n], np.zeros(n)).distance.min()
                                    for x in run.controller_records["x"][::5])
    assert closest[False] < -0.02, closest
    assert closest[True] >= D_MIN - 1e-4, closest
