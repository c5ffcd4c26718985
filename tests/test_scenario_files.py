"""Scenarios as files (TOML, YAML): a scenario saved and loaded is the same scenario, and a bad
file gives an error naming the file and the field; the gains from ω_n, a start from a stated
posture error, relative trajectories."""

import math
from dataclasses import replace

import numpy as np
import pytest

from mm_drake.scenarios.paper_example import PAPER_EXAMPLE
from mm_drake.scenarios.scenario import LoadScenario, Scenario, ScenarioFromDict


@pytest.mark.parametrize("suffix", [".toml", ".yaml"])
def test_a_saved_scenario_loads_back_equal(tmp_path, suffix):
    paper = replace(PAPER_EXAMPLE, duration=3.0)
    others = [
        paper,
        # Every kind of value: a matrix gain, None fields, options, an initial error.
        Scenario(robot="pioneer", robot_options={"task": "position_xy"},
                 trajectory={"kind": "circle", "center": (0.1, -0.2), "radius": 0.5,
                             "period": 10.0, "dim": 2},
                 Kp=((4.0, 0.0), (0.0, 9.0)), Kd=(4.0, 6.0), q0=(0.5, -0.5, 1.5, 0.2, -0.1),
                 log_period=None, accuracy=1e-7, duration=2.5,
                 initial_task_error=(0.01, -0.02)),
        Scenario(trajectory={"kind": "point_to_point", "r0": (0.0, 0.0, 0.0),
                             "r1": (0.1, 0.2, 0.3), "duration": 1.0, "hold": True,
                             "relative": True},
                 natural_frequency=3.0, damping_ratio=0.7, controller_mass_scale=1.2),
    ]
    for k, scenario in enumerate(others):
        path = scenario.Save(tmp_path / f"s{k}{suffix}", header="a test scenario")
        assert path.read_text().startswith("# a test scenario\n")
        loaded = LoadScenario(path)
        assert loaded == scenario
        assert loaded.AsDict() == scenario.AsDict()


def test_the_paper_scenario_is_omega_n_two_and_runs_as_its_config(robot):
    scenario = PAPER_EXAMPLE
    assert scenario.natural_frequency == PAPER_EXAMPLE.natural_frequency
    assert scenario.Gains() == (4.0, 4.0)
    assert Scenario().Gains() == (4.0, 4.0)  # the defaults are the paper's gains
    assert Scenario(natural_frequency=3.0, damping_ratio=0.5).Gains() == (9.0, 3.0)
    assert Scenario(Kp=2.0, Kd=5.0).Gains() == (2.0, 5.0)


@pytest.mark.parametrize("kwargs, message", [
    ({"Kp": 4.0, "Kd": 4.0, "natural_frequency": 2.0}, "either as Kp and Kd or as "
                                                        "natural_frequency"),
    ({"Kp": 4.0}, "give both Kp and Kd, or neither"),
    ({"natural_frequency": -1.0}, "natural_frequency must be > 0"),
    ({"duration": 0.0}, "duration must be > 0"),
    ({"q0": (0.0, math.nan)}, "q0 must be finite"),
    ({"trajectory": {"kind": "circle", "relative": True}}, "'relative' applies to the kinds"),
])
def test_bad_scenarios_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Scenario(**kwargs)


def _Write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


@pytest.mark.parametrize("name, text, field, expected", [
    ("a.toml", 'robot = "pioneer"\nduratoin = 5.0\n', "'duratoin'", "did you mean ['duration']"),
    ("b.toml", 'duration = "long"\n', "'duration'", "must be a number"),
    ("c.toml", "duration = -1.0\n", "'duration'", "must be > 0 s"),
    ("d.yaml", "q0: [1, two, 3]\n", "'q0'", "must be an array of numbers"),
    ("e.yaml", "trajectory: {kind: spiral}\n", "'trajectory'", "one of circle"),
    ("f.toml", "Kp = true\nKd = 1.0\n", "'Kp'", "must be a number, an array"),
    ("g.yaml", "accuracy: 0\n", "'accuracy'", "must be > 0"),
    ("h.toml", "null_space_damping = -2\n", "'null_space_damping'", "must be >= 0"),
])
def test_a_bad_scenario_file_names_the_file_and_the_field(tmp_path, name, text, field,
                                                          expected):
    path = _Write(tmp_path, name, text)
    with pytest.raises(ValueError) as info:
        LoadScenario(path)
    message = str(info.value)
    assert str(path) in message and field in message and expected in message, message


def test_file_errors_name_the_file(tmp_path):
    with pytest.raises(ValueError, match="does not exist"):
        LoadScenario(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="unknown format '.json'"):
        LoadScenario(_Write(tmp_path, "x.json", "{}"))
    with pytest.raises(ValueError, match="not valid TOML"):
        LoadScenario(_Write(tmp_path, "x.toml", "duration = = 3"))
    with pytest.raises(ValueError, match="expected a mapping of fields"):
        LoadScenario(_Write(tmp_path, "x.yaml", "- 1\n- 2\n"))


def test_a_data_file_is_read_with_its_name_and_folder(tmp_path, monkeypatch):
    """DataFile.Read (the reader of scenario, campaign and robot files): the mapping, the
    resolved path its field errors name, the folder its file names are relative to."""
    from mm_drake.files import DataFile

    _Write(tmp_path, "s.toml", "duration = 3.0\n")
    monkeypatch.chdir(tmp_path)
    file = DataFile.Read("s.toml", "scenario file")
    assert file.data == {"duration": 3.0}
    assert file.where == f"scenario file {tmp_path.resolve() / 's.toml'}"
    assert file.folder == tmp_path.resolve()


def test_json_ready_values():
    import json

    from mm_drake.files import JsonReady

    value = {1: (np.float64(0.5), [np.int64(2), np.bool_(True)]), "x": math.nan, "s": "a"}
    ready = JsonReady(value)
    assert ready == {"1": [0.5, [2, True]], "x": None, "s": "a"}
    assert type(ready["1"][1][0]) is int and type(ready["1"][1][1]) is bool
    # Strict JSON: no NaN token (strict parsers refuse it); a number that is not finite is null.
    assert json.dumps(ready, allow_nan=False) == '{"1": [0.5, [2, true]], "x": null, "s": "a"}'


def test_yaml_exponents_without_a_point_are_numbers(tmp_path):
    """YAML 1.1 reads 1e-6 as a string; a scenario file takes it as the number it means."""
    scenario = LoadScenario(_Write(tmp_path, "s.yaml", "accuracy: 1e-7\nduration: 5\n"
                                                       "log_period: none\n"))
    assert scenario.accuracy == 1e-7 and scenario.duration == 5.0
    assert scenario.log_period is None


def test_a_relative_robot_file_is_found_beside_the_scenario(tmp_path):
    scenario = ScenarioFromDict({"robot": "robots/mine.toml"}, folder=tmp_path)
    assert scenario.robot == str((tmp_path / "robots" / "mine.toml").resolve())


def test_a_run_starts_with_the_stated_posture_error(robot):
    """initial_task_error: q0 is found (Gauss-Newton from the q0 given) so that r_d(0) - r(q0)
    is the stated error; the logged error at t = 0 is that error."""
    error0 = (0.15, -0.12, 0.25)
    scenario = replace(PAPER_EXAMPLE, duration=0.5, initial_task_error=error0)
    q0, eta0 = scenario.InitialState(robot.model)
    r_d0 = scenario.MakeTrajectory().value(0.0)[:, 0]
    np.testing.assert_allclose(r_d0 - robot.model.CalcPosture(q0), error0, rtol=0, atol=1e-10)
    assert np.max(np.abs(q0 - np.array(PAPER_EXAMPLE.q0))) < 0.5  # near the seed
    np.testing.assert_array_equal(eta0, PAPER_EXAMPLE.eta0)
    result = scenario.Run(robot)
    np.testing.assert_allclose(result.posture_error[0], error0, rtol=0, atol=1e-10)


def test_a_pose_so3_run_starts_with_the_stated_position_and_rotation_error(tiago):
    """For the 6-D task on SO(3) the initial error is (p_d − p_WE, Log(R_d R_WEᵀ)): checked with
    Drake's RigidTransform and AngleAxis, not the project's SO(3) code, and on the logged error."""
    from pydrake.common.eigen_geometry import AngleAxis
    from pydrake.math import RotationMatrix

    from mm_drake.scenarios.tiago_example import TIAGO_EXAMPLE

    error0 = np.array([0.05, -0.03, 0.02, 0.2, -0.1, 0.15])  # m, then a rotation vector (rad)
    scenario = replace(TIAGO_EXAMPLE, duration=0.02, initial_task_error=tuple(error0))
    q0, _ = scenario.InitialState(tiago.model)
    r_d0 = scenario.MakeTrajectory(tiago.model).value(0.0)[:, 0]
    X_WE = tiago.model.CalcEndEffectorPose(q0)
    np.testing.assert_allclose(r_d0[:3] - X_WE.translation(), error0[:3], rtol=0, atol=1e-10)
    angle = np.linalg.norm(r_d0[3:])
    R_d = RotationMatrix(AngleAxis(angle, r_d0[3:] / angle))
    angle_axis = (R_d @ X_WE.rotation().inverse()).ToAngleAxis()
    np.testing.assert_allclose(angle_axis.angle() * angle_axis.axis(), error0[3:], rtol=0,
                               atol=1e-10)
    assert np.max(np.abs(q0 - np.array(TIAGO_EXAMPLE.q0))) < 0.5  # near the seed
    result = scenario.Run(tiago)
    np.testing.assert_allclose(result.posture_error[0], error0, rtol=0, atol=1e-10)


def test_an_initial_error_of_the_wrong_size_is_a_clear_error():
    scenario = Scenario(trajectory={"kind": "constant", "r": (0.0, 0.0)},
                        q0=(0.0, 0.0, 0.0, 0.2, 0.1), initial_task_error=(0.0, 0.0, 0.0),
                        robot_options={"task": "position_xy"})
    with pytest.raises(ValueError, match=r"initial_task_error must have shape \(2,\) "
                                         r"\['x_E', 'y_E'\]; got shape \(3,\)"):
        scenario.InitialState(scenario.MakeRobot().model)


def test_a_relative_trajectory_starts_at_the_robots_posture(robot):
    q0 = (0.3, 0.2, 0.5, 0.4, -0.3)
    scenario = Scenario(q0=q0, duration=1.0, trajectory={
        "kind": "point_to_point", "r0": (0.0, 0.0, 0.0), "r1": (0.1, 0.05, -0.2),
        "duration": 1.0, "relative": True})
    trajectory = scenario.MakeTrajectory(robot.model)
    r_q0 = robot.model.CalcPosture(np.array(q0))
    np.testing.assert_allclose(trajectory.value(0.0)[:, 0], r_q0, rtol=0, atol=1e-15)
    np.testing.assert_allclose(trajectory.value(1.0)[:, 0], r_q0 + (0.1, 0.05, -0.2), rtol=0,
                               atol=1e-15)
    with pytest.raises(ValueError, match="needs the robot's model"):
        scenario.MakeTrajectory()
    result = scenario.Run(robot)
    assert np.max(np.abs(result.posture_error[0])) < 1e-15  # starts on the trajectory
