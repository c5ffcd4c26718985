"""Bad input that used to be accepted with a wrong or meaningless result, or to fail with a
traceback from deep inside: each class fed here, and the message asserted (what was wrong,
what was expected). The Dask executor's cases are in test_bad_input_dask.py.

Classes: non-finite or non-numeric numbers in every trajectory's arrays (a NaN orientation was
accepted and refused only later by the controller); booleans given as numbers; a campaign too
large to list (its runs are made one at a time, and a limit says how many a campaign may have);
output paths that cannot be written (a folder for a file, a file for a folder, a parent that is
a file, an unwritable place); JSON that strict parsers refuse (NaN, Infinity); a misspelt
keyword argument; verification checks that ran the paper robot's motion on another robot, or
counted a check that cannot apply as a pass.
"""

import json
import math
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from mm_drake.analysis import verification as V
from mm_drake.campaigns import Budget, Campaign, Criteria, Grid, RunCampaign, Uniform
from mm_drake.campaigns.campaign import MAX_RUNS
from mm_drake.campaigns.executors import ProcessExecutor
from mm_drake.campaigns.results import LoadResults, Results, SaveFigure, WriteReport
from mm_drake.campaigns.runner import MANIFEST_NAME, RESULTS_NAME, ReadRecords
from mm_drake.files import (
    JsonReady,
    JsonText,
    OutputFolder,
    OutputPath,
    WriteDataFile,
    WriteJsonFile,
)
from mm_drake.systems.closed_loop import SimulationResult
from mm_drake.trajectories import (
    Circle,
    Constant,
    Lemniscate,
    PointToPoint,
    PoseCircle,
    PosePointToPoint,
    Waypoints,
)
from mm_drake.validation import FiniteVector, RealNumber, UnknownArgumentError

NAN, INF = float("nan"), float("inf")
#: A place no process may write, root included (sysfs refuses new files).
UNWRITABLE = Path("/sys/mm_drake_bad_input_test")


def StrictLoads(text):
    """json.loads that refuses NaN and Infinity, as strict parsers (JavaScript's, jq) do."""
    def Refuse(token):
        raise ValueError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=Refuse)


# ---- trajectories: every kind, every array argument, validated at construction --------------

_R = RollPitchYaw(0.1, -0.2, 0.3).ToRotationMatrix()
_X = RigidTransform(_R, [0.5, 0.0, 0.8])


def _NanRotation():
    return RotationMatrix(np.full((3, 3), NAN))  # Drake's release build does not check it


@pytest.mark.parametrize("make, message", [
    (lambda: PoseCircle([0, 0, 1], 0.5, 10, orientation=_NanRotation()),
     "PoseCircle: orientation must be a finite rotation; got [[nan"),
    (lambda: PoseCircle([0, 0, 1], 0.5, 10, orientation=RollPitchYaw(NAN, 0, 0)),
     "PoseCircle: orientation must be finite; got the roll-pitch-yaw angles [nan, 0.0, 0.0]"),
    (lambda: PoseCircle([0, 0, 1], 0.5, 10, orientation=RollPitchYaw(0, INF, 0)),
     "PoseCircle: orientation must be finite; got the roll-pitch-yaw angles [0.0, inf, 0.0]"),
    (lambda: PoseCircle([0, 0, 1], 0.5, 10, orientation=[[1, 0, 0], [0, 1, 0], [0, 0, NAN]]),
     "PoseCircle: orientation must be a finite rotation"),
    (lambda: PoseCircle([0, 0, 1], 0.5, 10, orientation=RotationMatrix(np.diag([2.0, 1, 1]))),
     "orientation must be a rotation matrix (orthonormal, determinant +1"),
    (lambda: PoseCircle([0, NAN, 1], 0.5, 10),
     "PoseCircle: center (c_x, c_y, c_z), m must be finite; entries [1]"),
    (lambda: PoseCircle([0, 0, 1], 0.5, 10, heading=np.array([1.0])),
     "heading must be 'tangent' or 'constant'"),
    (lambda: PosePointToPoint(RigidTransform(_NanRotation(), [0, 0, 0]), _X, 1.0),
     "PosePointToPoint: X0's rotation must be a finite rotation"),
    (lambda: PosePointToPoint(_X, RigidTransform(_R, [0, INF, 0]), 1.0),
     "PosePointToPoint: X1's position (m) must be finite; entries [1]"),
    (lambda: PosePointToPoint(([0, 0, 0], RollPitchYaw(0, NAN, 0)), _X, 1.0),
     "PosePointToPoint: X0's rotation must be finite; got the roll-pitch-yaw angles"),
    (lambda: PosePointToPoint(([0, 0, NAN], _R), _X, 1.0),
     "PosePointToPoint: X0's position (m) must be finite"),
    (lambda: Circle([NAN, 0], 1.0, 10.0), "Circle: center (c_x, c_y), m must be finite"),
    (lambda: Lemniscate([0, INF], 1.0, 10.0), "Lemniscate: center (c_x, c_y), m must be finite"),
    (lambda: PointToPoint([0, 0, NAN], [1, 1, 1], 2.0), "PointToPoint: r0 must be finite"),
    (lambda: PointToPoint([0, 0, 0], [1, True, 1], 2.0),
     "PointToPoint: r1 must be a vector of real numbers (not booleans or strings)"),
    (lambda: Constant(["0.1", 0.2]), "Constant: r must be a vector of real numbers (not "),
    (lambda: Waypoints([0, 1], [[0.0], [NAN]]),
     "Waypoints: points must be finite; the entries [[1, 0]]"),
    (lambda: Waypoints([0, 1], [[0.0], [True]]),
     "Waypoints: points must be an (N, p) array, one row per time (N = 2), of real numbers "
     "(not booleans or strings)"),
    (lambda: Waypoints([0, NAN], [[0.0], [1.0]]), "Waypoints: times must be finite"),
    (lambda: Circle([0, 0], 1.0, 10.0, dim=3.0), "Circle: dim must be 2 (x, y) or 3"),
])
def test_every_trajectory_array_is_checked_at_construction(make, message):
    with pytest.raises(ValueError) as info:
        make()
    assert message in str(info.value)


@pytest.mark.parametrize("make", [
    lambda hold: Circle([0, 0], 1.0, 10.0, hold=hold),
    lambda hold: Lemniscate([0, 0], 1.0, 10.0, hold=hold),
    lambda hold: PointToPoint([0.0], [1.0], 1.0, hold=hold),
    lambda hold: Waypoints([0, 1], [0.0, 1.0], hold=hold),
    lambda hold: Constant([1.0], hold=hold),
    lambda hold: PoseCircle([0, 0, 1], 0.5, 10, hold=hold),
    lambda hold: PosePointToPoint(_X, RigidTransform(_R, [0.6, 0.0, 0.8]), 1.0, hold=hold),
])
def test_hold_must_be_a_boolean(make):
    # "false" is True to Python: it would have held the trajectory.
    for bad in ("false", 0, 1.0, None):
        with pytest.raises(ValueError, match=r": hold must be True or False; got "):
            make(bad)
    assert make(np.bool_(True)).hold is True and make(False).hold is False


def test_a_valid_pose_trajectory_is_unchanged():
    traj = PosePointToPoint(_X, RigidTransform(RollPitchYaw(0.2, -0.1, 0.5).ToRotationMatrix(),
                                               [0.6, 0.1, 0.9]), 2.0)
    np.testing.assert_allclose(traj.CalcPose(0.0).GetAsMatrix4(), _X.GetAsMatrix4(),
                               atol=1e-15)


# ---- numbers and vectors at the boundary ----------------------------------------------------

def test_vectors_refuse_booleans_strings_and_numbers_beyond_the_doubles():
    with pytest.raises(ValueError, match=r"q0 must be a vector of 5 real numbers \(not "
                                         r"booleans or strings\); got \[True"):
        FiniteVector("q0", [True, 0.0, 0.0, 0.0, 0.0], 5)
    with pytest.raises(ValueError, match="not booleans or strings"):
        FiniteVector("q0", np.array(["1", "2"]))
    with pytest.raises(ValueError, match="must be a vector of real numbers; got"):
        FiniteVector("q0", [10**400])
    with pytest.raises(ValueError, match="x must be finite \\(m\\); got 1000.*beyond the "
                                         "largest double"):
        RealNumber("x", 10**400, "m")
    np.testing.assert_array_equal(FiniteVector("q0", (1, 2.5)), [1.0, 2.5])


# ---- misspelt keywords ------------------------------------------------------------------------

def _Base():
    from dataclasses import replace

    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

    return replace(PAPER_EXAMPLE, duration=1.0, initial_task_error=(0.0, 0.0, 0.0))


@pytest.mark.parametrize("make, message", [
    (lambda: Campaign(sample=3),
     "Campaign: unknown argument 'sample' (did you mean 'samples'?); the arguments are "
     "['name', 'scenario', 'vary', 'samples', 'seed', 'criteria', 'budget', 'metrics']"),
    (lambda: Campaign().Replace(seeed=2), "Campaign: unknown argument 'seeed' (did you mean "
                                          "'seed'?)"),
    (lambda: Criteria(position_tol=0.1), "Criteria: unknown argument 'position_tol' (did you "
                                         "mean 'position_tolerance'?)"),
    (lambda: Budget(max_evaluations=10), "Budget: unknown argument 'max_evaluations' (did you "
                                         "mean 'max_derivative_evaluations'?)"),
])
def test_a_misspelt_campaign_option_lists_the_valid_ones(make, message):
    with pytest.raises(UnknownArgumentError) as info:
        make()
    assert message in str(info.value)
    assert isinstance(info.value, ValueError) and isinstance(info.value, TypeError)


def test_a_misspelt_varied_field_names_the_close_ones():
    with pytest.raises(ValueError, match=r"campaign: vary 'duraton': unknown field 'duraton' in "
                                         r"'duraton'; did you mean \['duration'\]\? the "
                                         r"scenario's fields are \['robot'"):
        Campaign(scenario=_Base(), vary={"duraton": Grid((1.0, 2.0))})


# ---- a campaign too large to list -------------------------------------------------------------

def test_a_campaign_beyond_the_limit_is_refused_with_its_size():
    with pytest.raises(ValueError, match=r"campaign: 6e\+30 runs \(samples 10{30} x grid points "
                                         r"2 x 3\) is more than MAX_RUNS = 1e\+09; lower "
                                         r"samples"):
        Campaign(scenario=_Base(), samples=10**30,
                 vary={"duration": Grid((1.0, 2.0)), "natural_frequency": Grid((1.0, 2.0, 3.0))})


def test_grids_and_local_pools_too_large_to_make_are_refused():
    import os

    from mm_drake.campaigns.distributions import MAX_GRID_VALUES, DistributionFromData

    with pytest.raises(ValueError, match=r"grid: num = 1000000000 is more than MAX_GRID_VALUES = "
                                         r"1e\+06 \(a grid lists its values\)"):
        DistributionFromData({"grid": {"low": 0.0, "high": 1.0, "num": 10**9}})  # 8 GB of values
    assert len(DistributionFromData({"grid": {"low": 0.0, "high": 1.0,
                                              "num": MAX_GRID_VALUES}}).values) == MAX_GRID_VALUES
    cores = os.cpu_count() or 1
    with pytest.raises(ValueError, match=rf"ProcessExecutor: 1000000 worker processes on this "
                                         rf"machine's {cores} cores is more than 4 per core"):
        ProcessExecutor(10**6)
    with pytest.raises(ValueError, match="ProcessExecutor: runs_per_worker must be a whole "
                                         "number >= 1; got 0"):
        ProcessExecutor(1, runs_per_worker=0)


def _Record(task):
    """A run's record without simulating (the runner's and the files' part is tested)."""
    return {"index": task.index, "seed": task.seed, "parameters": dict(task.parameters),
            "status": "ok", "success": True, "failed_criteria": [], "failure": None,
            "final_position_error": task.parameters["initial_task_error[0]"],
            "max_condition_number": INF, "settling_time": NAN, "scenario": None, "timing": {}}


class _StopError(Exception):
    pass


def test_a_campaign_of_a_billion_runs_streams_and_resumes(tmp_path):
    """MAX_RUNS runs (6 grid points): nothing lists them. The first 3 runs in a few MB and well
    under a second of set-up (a list of 10⁹ indices alone is 8 GB), then resumed: the results
    file holds each run once."""
    campaign = Campaign(scenario=_Base(), samples=MAX_RUNS // 6, seed=3,
                        vary={"natural_frequency": Grid((1.0, 2.0, 3.0)),
                              "duration": Grid((1.0, 2.0)),
                              "initial_task_error[0]": Uniform(-0.1, 0.1)})
    assert len(campaign) == MAX_RUNS // 6 * 6
    last = campaign.Parameters(len(campaign) - 1)  # computed alone: no list of grid points
    assert last["natural_frequency"] == 3.0 and last["duration"] == 2.0

    def StopAfterThree(done, total, record):
        assert total == len(campaign)
        if record is not None and done == 3:
            raise _StopError

    tracemalloc.start()
    start = time.perf_counter()
    with pytest.raises(_StopError):
        RunCampaign(campaign, tmp_path, run=_Record, progress=StopAfterThree)
    elapsed = time.perf_counter() - start
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    assert peak < 20e6 and elapsed < 10.0, (peak, elapsed)
    assert [r["index"] for r in ReadRecords(tmp_path / RESULTS_NAME)] == [0, 1, 2]
    # Resumed, a range of runs asked for (never listed): the 3 done are skipped.
    info = RunCampaign(campaign, tmp_path, run=_Record, indices=range(5))
    assert (info["ran"], info["skipped"], info["total"]) == (2, 3, len(campaign))
    assert [r["index"] for r in ReadRecords(tmp_path / RESULTS_NAME)] == [0, 1, 2, 3, 4]
    with pytest.raises(ValueError, match=r"the runs asked for, range\(999999990, 1000000002\), "
                                         r"are not all runs of this campaign \(0\.\.999999995\)"):
        RunCampaign(campaign, tmp_path, run=_Record, indices=range(999_999_990, 1_000_000_002))
    with pytest.raises(ValueError, match=r"indices must be run numbers \(whole numbers in "
                                         r"0\.\.999999995\); got \[-1\]"):
        RunCampaign(campaign, tmp_path, run=_Record, indices=[-1, 2])
    with pytest.raises(ValueError, match="executor must be an mm_drake.campaigns Executor"):
        RunCampaign(campaign, tmp_path, executor="dask")


def test_local_processes_take_the_tasks_one_at_a_time(tmp_path):
    """An endless stream of tasks: the process pool takes only what its workers need."""
    campaign = Campaign(scenario=_Base(), samples=10, vary={
        "initial_task_error[0]": Uniform(-0.1, 0.1)})
    taken = []

    def Tasks():
        index = 0
        while True:  # endless: a list of them would never end
            taken.append(index)
            yield campaign.Task(index % len(campaign))
            index += 1

    with ProcessExecutor(1, runs_per_worker=None) as executor:
        stream = executor.Map(_Record, Tasks())
        records = [next(stream)[1] for _ in range(3)]
        stream.close()
    assert [r["index"] for r in records] == [0, 1, 2]
    assert len(taken) <= 4, taken


# ---- output paths -----------------------------------------------------------------------------

def _Result():
    """A small SimulationResult (3 samples of a 2-coordinate robot), with the stats a run has:
    None (max_step) and NaN (accuracy of a fixed-step integrator) among them."""
    n = 3
    times = np.array([0.0, 0.1, 0.2])
    two = np.arange(2 * n, dtype=float).reshape(n, 2)
    return SimulationResult(
        times=times, q=two, eta=two, r=two, rdot=two, r_d=two, rdot_d=two, rddot_d=two,
        tau=two, lambda_=np.zeros((n, 0)), manipulability=np.ones(n), posture_error=two,
        posture_error_rate=two,
        stats={"integrator": "runge_kutta3", "max_step": None, "accuracy": NAN,
               "real_time_factor": INF, "steps": 3},
        names={"q": ["x", "y"], "task": "position_xy"}, units={"q": ("m", "m")})


@pytest.mark.parametrize("save, name", [("SaveCsv", "sim.csv"), ("SaveNpz", "sim.npz")])
def test_saving_a_result_names_the_path_it_cannot_write(tmp_path, save, name):
    result = _Result()
    what = "CSV file" if save == "SaveCsv" else "npz file"
    with pytest.raises(ValueError, match=f"{what} {tmp_path} is a folder; expected a file name "
                                         "in it"):
        getattr(result, save)(tmp_path)
    (tmp_path / "a_file").write_text("x")
    with pytest.raises(ValueError, match=rf"{what} {tmp_path}/a_file/sub/{name}: "
                                         rf"{tmp_path}/a_file is a file, not a folder"):
        getattr(result, save)(tmp_path / "a_file" / "sub" / name)
    if UNWRITABLE.parent.is_dir():
        with pytest.raises(ValueError, match=rf"{what} {UNWRITABLE}/{name}: cannot create its "
                                             rf"folder {UNWRITABLE}: (Permission denied|"
                                             r"Operation not permitted)"):
            getattr(result, save)(UNWRITABLE / name)
        # Root passes os.access, the write itself fails; another user is refused before it.
        with pytest.raises(ValueError, match=rf"{what} {UNWRITABLE.parent}/{name}: (cannot be "
                                             r"written: Permission denied|the folder /sys is "
                                             r"not writable)"):
            getattr(result, save)(UNWRITABLE.parent / name)
    # A missing parent is made.
    path = getattr(result, save)(tmp_path / "new" / "deeper" / name)
    assert path == tmp_path / "new" / "deeper" / name and path.stat().st_size > 0


def test_an_npz_file_reads_back_whole_without_pickles_and_its_json_is_strict(tmp_path):
    result = _Result()
    with pytest.raises(ValueError, match=r"SaveNpz: .*/sim\.data: expected a file name ending "
                                         r"in \.npz; got the ending '\.data'"):
        result.SaveNpz(tmp_path / "sim.data")  # numpy would have written sim.data.npz
    path = result.SaveNpz(tmp_path / "sim.npz")
    data = np.load(path)  # allow_pickle=False: every key readable
    values = {key: data[key] for key in data.files}
    assert "stats_max_step" not in values  # None: in the JSON only
    assert str(values["stats_integrator"]) == "runge_kutta3" and int(values["stats_steps"]) == 3
    stats = StrictLoads(str(values["stats"]))
    assert stats["max_step"] is None and stats["accuracy"] is None  # null: NaN
    assert stats["real_time_factor"] is None and stats["steps"] == 3  # null: inf


def test_data_and_json_files_name_the_path_they_cannot_write(tmp_path):
    (tmp_path / "file").write_text("x")
    with pytest.raises(ValueError, match=rf"campaign file {tmp_path}/c\.toml is a folder"):
        (tmp_path / "c.toml").mkdir()
        Campaign().Save(tmp_path / "c.toml")
    with pytest.raises(ValueError, match=rf"scenario file {tmp_path}/file/s\.yaml: "
                                         rf"{tmp_path}/file is a file, not a folder"):
        WriteDataFile(tmp_path / "file" / "s.yaml", {"a": 1}, "scenario file")
    with pytest.raises(ValueError, match=rf"summary {tmp_path} is a folder"):
        WriteJsonFile(tmp_path, {"a": 1}, "summary")
    with pytest.raises(ValueError, match=rf"results folder {tmp_path}/file is a file, not a "
                                         r"folder"):
        RunCampaign(Campaign(), tmp_path / "file", run=_Record)
    with pytest.raises(ValueError, match=rf"report folder {tmp_path}/file/out is inside the "
                                         rf"file {tmp_path}/file, not a folder"):
        WriteReport(Results([]), tmp_path / "file" / "out")
    with pytest.raises(ValueError, match="figure: expected a file name"):
        SaveFigure(None, "")
    with pytest.raises(ValueError, match=rf"figure {tmp_path} is a folder"):
        SaveFigure(None, tmp_path)
    if UNWRITABLE.parent.is_dir():
        with pytest.raises(ValueError, match=rf"results folder {UNWRITABLE}: cannot create it: "):
            OutputFolder(UNWRITABLE, "results folder")
    assert OutputPath(tmp_path / "x" / "y.json", "summary") == tmp_path / "x" / "y.json"


def test_a_folder_given_for_a_data_file_is_named_so(tmp_path):
    from mm_drake.campaigns import LoadCampaign

    (tmp_path / "c.toml").mkdir()
    with pytest.raises(ValueError, match=rf"campaign file '{tmp_path}/c\.toml' is a folder; "
                                         r"expected a TOML or YAML file"):  # "does not exist"
        LoadCampaign(tmp_path / "c.toml")


def test_checks_over_no_sample_are_refused(planar):
    for make in (lambda: V.CheckJacobianAgainstAutoDiff(planar.model, num=0),
                 lambda: V.CheckReducedVsConstrained(planar, num=-3),
                 lambda: V.RandomActuatorVelocities(planar.model, 2.5)):
        with pytest.raises(ValueError, match=r"the number of samples must be a whole number >= 1 "
                                             r"\(a check over no sample cannot fail\); got "):
            make()
    with pytest.raises(ValueError, match=r"CheckClosedLoop: duration must be >= 0\.1 \(s\); "
                                         r"got 0\.0"):
        V.CheckClosedLoop(planar, duration=0.0)
    with pytest.raises(ValueError, match=r"SimulateUnforced: duration must be >= 0\.01 \(s\); "
                                         r"got 0"):
        V.CheckEnergyAndConstraintAlongTrajectory(planar, duration=0)


# ---- strict JSON -----------------------------------------------------------------------------

def test_json_text_writes_non_finite_numbers_as_null():
    data = {"a": INF, "b": [NAN, 1.5, -INF], "c": np.float64(INF), "d": np.array([1.0, NAN]),
            "e": (np.int64(2), np.bool_(True)), "f": Path("x/y"), 3: "three"}
    assert StrictLoads(JsonText(data)) == {"a": None, "b": [None, 1.5, None], "c": None,
                                           "d": [1.0, None], "e": [2, True], "f": "x/y",
                                           "3": "three"}
    assert JsonReady(NAN) is None and JsonReady(2.0) == 2.0


def test_campaign_files_are_strict_json(tmp_path):
    campaign = Campaign(scenario=_Base(), samples=3, vary={
        "initial_task_error[0]": Uniform(-0.1, 0.1)})
    RunCampaign(campaign, tmp_path, run=_Record)
    lines = (tmp_path / RESULTS_NAME).read_text().splitlines()
    records = [StrictLoads(line) for line in lines]
    assert [r["max_condition_number"] for r in records] == [None] * 3  # inf
    assert [r["settling_time"] for r in records] == [None] * 3  # NaN
    StrictLoads((tmp_path / MANIFEST_NAME).read_text())
    results = LoadResults(tmp_path)
    assert np.all(np.isnan(results.Column("max_condition_number")))  # null reads as NaN
    report = WriteReport(results, tmp_path / "report")
    text = (tmp_path / "report" / "report.json").read_text()
    assert StrictLoads(text)["runs"] == 3 and report["runs"] == 3
    # A resume reads them back (the fingerprint is that of the same campaign).
    assert RunCampaign(campaign, tmp_path, run=_Record)["skipped"] == 3


def test_results_refuse_meaningless_arguments(tmp_path):
    results = Results([{"index": 0, "status": "ok", "success": True, "x": 1.0, "e": 0.1},
                       {"index": 1, "status": "ok", "success": False, "x": 2.0, "e": 0.3}])
    with pytest.raises(ValueError, match=r"Worst: count must be a whole number >= 0; got -1"):
        results.Worst("e", -1)  # a slice [:-1]: every run but one
    with pytest.raises(ValueError, match=r"Table: bins must be a whole number >= 1 .*got 0"):
        results.Table("x", bins=0)
    with pytest.raises(ValueError, match=r"Table: quantile must be a number in \[0, 1\] .*got 95"):
        results.Table("x", value="e", quantile=95)
    (tmp_path / RESULTS_NAME).write_text('{"index": "zero"}\n')
    with pytest.raises(ValueError, match=r"line 1 is not a run's record \(a JSON object with a "
                                         r"whole-number \"index\"\)"):
        LoadResults(tmp_path)
    (tmp_path / RESULTS_NAME).write_text('{"index": 0}\n')
    (tmp_path / MANIFEST_NAME).write_text("{not json")
    with pytest.raises(ValueError, match=r"campaign\.json: not a campaign manifest \(not JSON"):
        LoadResults(tmp_path)


def test_verification_rows_are_strict_json():
    rows = [V.CheckResult("diverged", INF, 1.0, 3, "x"), V.SkippedCheck("n/a", "why")]
    data = StrictLoads(json.dumps([r.as_dict() for r in rows]))
    assert data[0]["max_error"] is None and data[0]["passed"] is False
    assert data[1] == {"name": "n/a", "max_error": None, "tolerance": V.TOL_EXACT, "samples": 0,
                       "reference": "", "bound": "upper", "skipped": "why", "passed": True}


# ---- verification: what makes sense for the robot checked --------------------------------------

def _PlanarRobotFile(folder):
    """The tests' cartbot with its arm made planar (shoulder, elbow and wrist about z) and its
    joints limited to ±0.5 rad, task planar_pose: a valid custom planar robot, which the paper
    robot's Figure 2 circle (1 m about the origin, from a start metres away) swung 0.29 rad past
    a limit."""
    sys.path.insert(0, str(Path(__file__).parent))
    from cartbot import CartbotUrdf

    text = CartbotUrdf().replace('rpy="0.05 0 0" axis="0 1 0"', 'rpy="0 0 0" axis="0 0 1"')
    text = text.replace('<origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 1 0"/>',
                        '<origin xyz="0.2 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>')
    text = text.replace('rpy="0 0.2 0"', 'rpy="0 0 0"')
    text = text.replace('lower="-2.5" upper="2.5"', 'lower="-0.5" upper="0.5"')
    assert text.count('axis xyz="0 0 1"') == 5  # 3 arm joints, the wheels' axles
    (folder / "planar.urdf").write_text(text)
    robot_file = folder / "planar.toml"
    robot_file.write_text('urdf = "planar.urdf"\nbase = "differential_drive"\n'
                          'end_effector = "tool_link"\ntask = "planar_pose"\n'
                          'wheel_joints = ["wheel_left_joint", "wheel_right_joint"]\n')
    return robot_file


@pytest.fixture(scope="module")
def planar(tmp_path_factory):
    from mm_drake.robots import LoadRobotFile

    return LoadRobotFile(_PlanarRobotFile(tmp_path_factory.mktemp("planar")))


def test_the_closed_loop_check_of_a_custom_planar_robot_stays_near_its_start(planar):
    q0, _ = V.ClosedLoopCheckState(planar)
    trajectory = V._CheckTrajectory(planar, q0, 3.0)
    assert not isinstance(trajectory, Circle)  # the paper's circle is the paper robot's
    r0 = planar.model.CalcPosture(q0)
    start = trajectory.value(0.0)[:, 0]
    np.testing.assert_allclose(start - r0, V.CHECK_INITIAL_OFFSET[:3], atol=1e-12)
    eq10, limits = V.CheckClosedLoop(planar, duration=3.0)
    assert eq10.passed and eq10.max_error < 1e-7, eq10
    assert limits.passed and limits.max_error > 0.05, limits  # was -0.29 rad on the circle


def test_checks_that_do_not_apply_are_skipped_with_the_reason(planar):
    results = V.RunKinematicChecks(planar, quick=True)
    skipped = {r.name: r.skipped for r in results if r.skipped is not None}
    assert skipped == {
        "symbolic p_WE(q) = the paper robot's closed form":
            "only the paper's robot (PioneerCyton5Dof) has this closed form; UrdfRobot is "
            "checked against Drake's MultibodyPlant above",
        "standard DH = modified DH (X_WE, J)":
            "only the paper's robot is given by DH tables in both conventions"}
    assert all(r.passed for r in results)
    assert all(r.max_error <= r.tolerance for r in results if r.skipped is None and
               r.bound == "upper")
    text = V.FormatChecks(results)
    ran = len(results) - 2
    assert f"{ran} of {ran} checks passed; 2 skipped (they do not apply to this robot)" in text
    assert "skipped: only the paper's robot (PioneerCyton5Dof)" in text
    with pytest.raises(ValueError, match=r"CheckSymbolicEndEffectorPosition: the closed form is "
                                         r"the paper robot's, q = \('x', 'y', 'phi', 'theta4', "
                                         r"'theta5'\); this model's q starts \('x', 'y', 'phi', "
                                         r"'shoulder', 'elbow'\)"):
        V.CheckSymbolicEndEffectorPosition(planar.model)


def test_the_constraint_checks_are_skipped_on_a_base_without_one(tmp_path):
    sys.path.insert(0, str(Path(__file__).parent))
    from cartbot import CartbotUrdf

    from mm_drake.robots import FromUrdf

    (tmp_path / "cartbot.urdf").write_text(CartbotUrdf())
    omni = FromUrdf(tmp_path / "cartbot.urdf", base="omnidirectional",
                    end_effector="tool_link", task="position")
    assert omni.model.num_constraints() == 0
    results = (V.CheckConstraintAnnihilation(omni.model, 10)
               + V.CheckGeneratedDynamicsAgainstGeneric(omni, num=3))
    by_name = {r.name: r for r in results}
    reason = "the base has no nonholonomic constraint (k = 0): A(q) has no column"
    assert by_name["A^T S = 0 (eq. 3)"].skipped == reason
    assert by_name["generated lambda = generic"].skipped == reason + " (no lambda)"
    assert math.isnan(by_name["A^T S = 0 (eq. 3)"].max_error)
    ran = [r for r in results if r.skipped is None]
    assert len(ran) == 3 and all(r.passed for r in ran)
