"""Monte Carlo campaigns: the runs a campaign makes, their metrics, failures recorded, the same
results on every executor and worker count, resuming, a killed worker, bad campaign files, the
analyses and the command line.

The campaigns here are small (a few runs of 1 s of the paper's closed loop); the long studies
are scripts in studies/.
"""

import functools
import json
import os
import signal
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from mm_drake.campaigns import (
    Budget,
    Campaign,
    Choice,
    Criteria,
    DaskExecutor,
    Grid,
    LoadCampaign,
    LoadResults,
    Normal,
    ProcessExecutor,
    RunCampaign,
    RunOne,
    RunSeed,
    SequentialExecutor,
    Uniform,
    WriteReport,
)
from mm_drake.campaigns.runner import RESULTS_NAME, ReadRecords
from mm_drake.scenarios.paper_example import PAPER_EXAMPLE
from mm_drake.scenarios.scenario import LoadScenario, Scenario

REPO = Path(__file__).resolve().parents[1]
DURATION = 1.0


def _Base(duration=DURATION):
    return replace(PAPER_EXAMPLE, duration=duration, initial_task_error=(0.0, 0.0,
                                                                                      0.0))


def _SmallCampaign(**changes):
    """6 runs: 2 mass scales x 3 random initial errors, 1 s each."""
    fields = dict(name="small", scenario=_Base(), seed=7, samples=3,
                  vary={"controller_mass_scale": Grid((0.8, 1.2)),
                        "initial_task_error[0]": Uniform(-0.1, 0.1),
                        "initial_task_error[2]": Normal(0.0, 0.05)},
                  criteria=Criteria(position_tolerance=0.05, angle_tolerance=0.05))
    fields.update(changes)
    return Campaign(**fields)


def _Deterministic(records):
    """The records without their timing (wall-clock times, host, pid), by index."""
    return sorted(({k: v for k, v in r.items() if k != "timing"} for r in records),
                  key=lambda r: r["index"])


# ---- the runs a campaign makes ---------------------------------------------------------------


def test_runs_are_grid_points_times_random_draws_from_drakes_generator():
    from pydrake.common import RandomGenerator
    from pydrake.common.schema import Gaussian
    from pydrake.common.schema import Uniform as DrakeUniform

    campaign = _SmallCampaign()
    assert len(campaign) == 6
    values = [campaign.Parameters(i) for i in range(6)]
    assert [v["controller_mass_scale"] for v in values] == [0.8] * 3 + [1.2] * 3
    for i, v in enumerate(values):
        # Run i's draws are Drake's distributions on a generator seeded from (seed, i) alone.
        generator = RandomGenerator(RunSeed(7, i))
        assert v["initial_task_error[0]"] == DrakeUniform(-0.1, 0.1).Sample(generator)
        assert v["initial_task_error[2]"] == Gaussian(0.0, 0.05).Sample(generator)
    assert len({v["initial_task_error[0]"] for v in values}) == 6  # every run its own draw
    # A run drawn alone is the run of the campaign; another seed draws other values.
    assert campaign.Parameters(4) == values[4]
    assert _SmallCampaign(seed=8).Parameters(4) != values[4]
    scenario = campaign.Scenario(4)
    assert scenario.controller_mass_scale == 1.2
    assert scenario.initial_task_error == (values[4]["initial_task_error[0]"], 0.0,
                                           values[4]["initial_task_error[2]"])
    with pytest.raises(ValueError, match=r"run index must be in \[0, 6\)"):
        campaign.Parameters(6)


def test_grids_cross_and_choices_draw():
    campaign = Campaign(scenario=_Base(), vary={
        "natural_frequency": Grid.Linspace(1.0, 3.0, 3), "accuracy": Grid((1e-6, 1e-7)),
        "integrator": Choice(("runge_kutta3", "runge_kutta5"))}, samples=2)
    assert len(campaign) == 12
    points = [(campaign.Parameters(i)["natural_frequency"], campaign.Parameters(i)["accuracy"])
              for i in range(0, 12, 2)]
    assert points == [(1.0, 1e-6), (1.0, 1e-7), (2.0, 1e-6), (2.0, 1e-7), (3.0, 1e-6),
                      (3.0, 1e-7)]
    drawn = {campaign.Parameters(i)["integrator"] for i in range(12)}
    assert drawn == {"runge_kutta3", "runge_kutta5"}


@pytest.mark.parametrize("suffix", [".toml", ".yaml"])
def test_a_saved_campaign_loads_back_the_same(tmp_path, suffix):
    campaign = _SmallCampaign(budget=Budget(max_derivative_evaluations=10_000,
                                            max_wall_time=30.0),
                              criteria=Criteria(settle_by=0.5, tau_limit=(50.0, 5.0, 5.0, 5.0)),
                              metrics=("model_error_bound",))
    loaded = LoadCampaign(campaign.Save(tmp_path / f"c{suffix}"))
    assert loaded == campaign
    assert loaded.Fingerprint() == campaign.Fingerprint()
    assert [loaded.Parameters(i) for i in range(6)] == [campaign.Parameters(i) for i in range(6)]


# ---- bad campaign files -----------------------------------------------------------------------

_GOOD = """name = "c"
samples = 2
[scenario]
duration = 1.0
q0 = [0.9, -0.4, 1.45, 0.25, -0.25]
[vary]
controller_mass_scale = {grid = [0.8, 1.2]}
"""


@pytest.mark.parametrize("text, field, expected", [
    # an unknown field, at the top, in the scenario, in the criteria
    ("seeed = 3\n" + _GOOD, "'seeed'", "did you mean ['seed']"),
    (_GOOD.replace("duration = 1.0", "duraton = 1.0"), "'scenario.duraton'",
     "did you mean ['duration']"),
    (_GOOD + "[criteria]\nposition_tolerence = 0.1\n", "'criteria.position_tolerence'",
     "did you mean ['criteria.position_tolerance'"),
    # a wrong type
    (_GOOD.replace("samples = 2", 'samples = "two"'), "'samples'", "a whole number >= 1"),
    (_GOOD.replace("duration = 1.0", 'duration = "1 s"'), "'scenario.duration'",
     "must be a number"),
    (_GOOD + "[budget]\nmax_derivative_evaluations = 2.5\n",
     "'budget.max_derivative_evaluations'", "a whole number >= 1"),
    # an empty distribution
    (_GOOD + 'natural_frequency = {grid = []}\n', "'vary.natural_frequency'",
     "the list of values is empty"),
    (_GOOD + '"q0[0]" = {uniform = [1.0, 1.0]}\n', "'vary.q0[0]'", "the range is empty"),
    (_GOOD + 'duration = {choice = []}\n', "'vary.duration'", "the list of values is empty"),
    (_GOOD + 'duration = {normal = [1.0, 0.0]}\n', "'vary.duration'", "std must be > 0"),
    # a negative duration
    (_GOOD.replace("duration = 1.0", "duration = -1.0"), "'scenario.duration'",
     "must be > 0 s"),
    (_GOOD + 'duration = {grid = [-1.0, 1.0]}\n', "'vary.duration'", "duration must be > 0"),
    # paths that lead nowhere
    (_GOOD + '"eta0[1]" = {uniform = [0.0, 0.1]}\n', "'vary.eta0[1]'", "not set (None)"),
    (_GOOD + '"q0[7]" = {uniform = [0.0, 0.1]}\n', "'vary.q0[7]'", "past the end"),
    (_GOOD + 'mass = {uniform = [0.0, 0.1]}\n', "'vary.mass'", "unknown field 'mass'"),
    (_GOOD + 'duration = {gaussian = [1.0, 0.1]}\n', "'vary.duration'",
     "unknown distribution 'gaussian'"),
])
def test_a_bad_campaign_file_names_the_file_and_the_field(tmp_path, text, field, expected):
    path = tmp_path / "campaign.toml"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        LoadCampaign(path)
    message = str(info.value)
    assert str(path.resolve()) in message, message
    assert field in message, message
    assert expected in message, message


def test_a_good_campaign_file_loads(tmp_path):
    path = tmp_path / "campaign.toml"
    path.write_text(_GOOD)
    campaign = LoadCampaign(path)
    assert len(campaign) == 4 and campaign.scenario.duration == 1.0


# ---- one run's record ------------------------------------------------------------------------


def test_a_runs_metrics_are_those_of_its_simulation(robot):
    """The record's numbers are the simulation's (same arithmetic: equal to the last bit) and
    the metrics mean what they say."""
    campaign = _SmallCampaign(criteria=Criteria(position_tolerance=0.01, angle_tolerance=0.01,
                                                settle_by=0.8, tau_limit=1.0))
    record = RunOne(campaign.Task(1))
    assert record["status"] == "ok" and record["failure"] is None
    result = campaign.Scenario(1).Run(robot)
    e = result.posture_error
    assert record["initial_error"] == e[0].tolist()
    assert record["final_error"] == e[-1].tolist()
    assert record["peak_error"] == np.max(np.abs(e), axis=0).tolist()
    assert record["final_position_error"] == float(np.linalg.norm(e[-1, :2]))
    assert record["final_angle_error"] == abs(float(e[-1, 2]))
    assert record["peak_tau"] == np.max(np.abs(result.tau), axis=0).tolist()
    assert record["peak_lambda"] == np.max(np.abs(result.lambda_), axis=0).tolist()
    assert record["min_manipulability"] == float(result.manipulability.min())
    assert record["derivative_evaluations"] == result.stats["derivative_evaluations"]
    assert record["steps"] == result.stats["steps"]
    # τ peaks at about 17 N: over a 1 N limit.
    assert record["tau_limit_active"] is True and "tau_limit" in record["failed_criteria"]
    assert record["success"] is False
    # The settling time: from there on both norms are within tolerance, just before not.
    position = np.linalg.norm(e[:, :2], axis=1)
    angle = np.abs(e[:, 2])
    inside = (position <= 0.01) & (angle <= 0.01)
    t_s = record["settling_time"]
    if t_s is not None:
        k = int(np.searchsorted(result.times, t_s))
        assert result.times[k] == t_s and np.all(inside[k:]) and (k == 0 or not inside[k - 1])
    else:
        assert not inside[-1]
    tail = result.times >= 0.8 * (1 - 1e-12)
    assert record["tail_position_error"] == float(np.max(position[tail]))
    # The nonholonomic constraint holds along the run to round-off (q̇ = S η, Aᵀ S = 0).
    assert record["max_constraint_violation"] < 1e-15
    assert record["singularity_damping_active"] is False
    condition = max(np.linalg.cond(robot.model.CalcB(q)) for q in result.q)
    assert record["max_condition_number"] == pytest.approx(condition, rel=1e-12)
    assert record["scenario"] == json.loads(json.dumps(campaign.Scenario(1).AsDict()))
    assert record["coordinates"]["error"] == ["x_E", "y_E", "phi_E"]


def test_the_model_error_bound_holds_and_is_tight():
    """For s = 0.8 and 1.2 (the closed-loop test's masses) from an initial error, the error
    stays inside the bound from the perturbed error dynamics, and comes within a factor 2."""
    campaign = Campaign(scenario=_Base(duration=6.0), seed=1, vary={
        "controller_mass_scale": Grid((0.8, 1.2)),
        "initial_task_error": Uniform((-0.1, -0.1, -0.2), (0.1, 0.1, 0.2))},
        criteria=Criteria(settle_by=4.0), metrics=("model_error_bound",))
    for i in range(len(campaign)):
        record = RunOne(campaign.Task(i))
        assert record["status"] == "ok", record["failure"]
        assert record["bound_holds"] is True and record["bound_convolution_holds"] is True
        tail = record["tail_position_error"]
        sup_bound = record["bound_tail_position_error"]
        convolution_bound = record["bound_convolution_tail_position_error"]
        # Past the transient, the error is the model error's: a fraction of the sup-norm bound
        # (as in the closed-loop test), nearly all of the convolution bound.
        assert 0.3 * sup_bound < tail <= convolution_bound <= sup_bound, record
        assert tail > 0.8 * convolution_bound, (tail, convolution_bound)
        # By t = 4 s the free response of the initial error has decayed (to ~10 % of the
        # bound): the sup-norm bound is nearly its forced part.
        assert sup_bound < 1.2 * np.linalg.norm(record["bound_forced"][:2]) + 1e-6


def test_a_failing_run_is_recorded_and_the_campaign_goes_on(tmp_path):
    """An invalid draw, an exception in the run and a used-up budget are recorded with their
    kind and message; the other runs run."""
    campaign = Campaign(name="failing", scenario=_Base(), vary={
        "integrator": Grid(("runge_kutta3", "no_such_scheme")),
        "controller_mass_scale": Grid((1.0, -1.0))},
        criteria=Criteria(position_tolerance=1.0, angle_tolerance=1.0))
    info = RunCampaign(campaign, tmp_path)
    assert info["ran"] == 4
    records = {r["index"]: r for r in ReadRecords(tmp_path / RESULTS_NAME)}
    assert records[0]["status"] == "ok" and records[0]["failure"] is None
    assert records[1]["failure"]["kind"] == "invalid"
    assert "controller_mass_scale must be > 0" in records[1]["failure"]["message"]
    assert records[2]["failure"]["kind"] == "exception"
    assert "unknown integrator 'no_such_scheme'" in records[2]["failure"]["message"]
    assert records[3]["failure"]["kind"] == "invalid"
    assert all(not records[i]["success"] for i in (1, 2, 3))
    budget = Campaign(name="budget", scenario=_Base(),
                      budget=Budget(max_derivative_evaluations=30))
    record = RunOne(budget.Task(0))
    assert record["failure"]["kind"] == "budget"
    assert "max_derivative_evaluations=30" in record["failure"]["message"]
    record = RunOne(Campaign(name="wall", scenario=_Base(),
                             budget=Budget(max_wall_time=1e-9)).Task(0))
    assert record["failure"]["kind"] == "budget"
    assert "max_wall_time=1e-09" in record["failure"]["message"]
    results = LoadResults(tmp_path)
    assert results.FailureCounts() == {"invalid": 2, "exception": 1}
    assert results.SuccessRate() == 0.25


def test_a_diverging_run_is_recorded_as_diverged():
    """Explicit Euler at a 0.1 s step (logs at 10 Hz) with ω_n = 40 rad/s (|λ| h = 4, past its
    stability limit 2): the error grows without bound."""
    campaign = Campaign(name="diverging", scenario=replace(
        _Base(duration=3.0), integrator="explicit_euler", natural_frequency=40.0,
        log_period=0.1))
    record = RunOne(campaign.Task(0))
    assert record["status"] == "failed" and record["failure"]["kind"] == "divergence", record
    assert record["success"] is False


def test_the_joint_limit_margin_is_the_distance_to_the_urdfs_limits():
    """TIAGo held at rest where it starts (a constant relative posture): the margin is that of
    q0 to the URDF's limits, the torso 0.04 m above its lower limit 0."""
    q0 = (0.0, 0.0, 0.0, 0.04, 0.2, -1.0, -0.2, 1.5, -1.5, 0.5, 0.0)
    campaign = Campaign(name="tiago", scenario=Scenario(
        robot="tiago", q0=q0, duration=0.5, null_space="damping",
        trajectory={"kind": "constant", "r": (0.0,) * 6, "relative": True}),
        criteria=Criteria(min_joint_limit_margin=0.05))
    record = RunOne(campaign.Task(0))
    assert record["status"] == "ok", record["failure"]
    assert record["joint_limit_joint"] == "torso_lift_joint"
    assert abs(record["joint_limit_margin"] - 0.04) < 1e-9
    assert record["failed_criteria"] == ["joint_limits"]


# ---- executors -------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sequential(tmp_path_factory):
    """The small campaign's records, run in this process."""
    out = tmp_path_factory.mktemp("sequential")
    RunCampaign(_SmallCampaign(), out, SequentialExecutor())
    return _Deterministic(ReadRecords(out / RESULTS_NAME))


@pytest.mark.parametrize("workers", [1, 2])
def test_local_processes_give_bit_identical_results(sequential, tmp_path, workers):
    # One worker replaced by a fresh process every 2 runs: the same results again.
    runs_per_worker = 2 if workers == 1 else None
    with ProcessExecutor(workers, runs_per_worker=runs_per_worker) as executor:
        RunCampaign(_SmallCampaign(), tmp_path, executor)
    records = ReadRecords(tmp_path / RESULTS_NAME)
    assert _Deterministic(records) == sequential
    pids = [r["timing"]["pid"] for r in sorted(records, key=lambda r: r["index"])]
    if workers == 2:
        assert len(set(pids)) == 2  # both workers ran runs
    else:
        assert len(set(pids)) == 3 and pids[0] == pids[1] != pids[2] == pids[3] != pids[4]


def test_a_dask_local_cluster_gives_bit_identical_results(sequential, tmp_path):
    with DaskExecutor(workers=2) as executor:
        RunCampaign(_SmallCampaign(), tmp_path, executor)
    records = ReadRecords(tmp_path / RESULTS_NAME)
    assert _Deterministic(records) == sequential
    assert len({r["timing"]["pid"] for r in records}) == 2
    assert os.getpid() not in {r["timing"]["pid"] for r in records}


def _StartAndWaitFor(argv, log, pattern, timeout=60.0):
    """Starts ``argv`` writing to ``log``; returns the process and the first match of
    ``pattern`` in the log (waiting for it)."""
    import re
    import time

    process = subprocess.Popen(argv, stdout=log.open("w"), stderr=subprocess.STDOUT,
                               env={**os.environ, "PYTHONPATH": str(REPO)})
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        match = re.search(pattern, log.read_text())
        if match:
            return process, match
        if process.poll() is not None:
            break
        time.sleep(0.1)
    process.kill()
    raise AssertionError(f"{argv[:2]} did not start: {log.read_text()[-2000:]}")


def test_a_cluster_started_with_the_documented_commands(sequential, tmp_path):
    """`dask scheduler` and `dask worker ADDRESS` (on this machine, loopback only), then the
    executor at the scheduler's address: the same results."""
    dask = str(Path(sys.executable).with_name("dask"))
    processes = []
    try:
        scheduler, match = _StartAndWaitFor(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard"],
            tmp_path / "scheduler.log", r"Scheduler at:\s+(tcp://127\.0\.0\.1:\d+)")
        processes.append(scheduler)
        address = match.group(1)
        worker, _ = _StartAndWaitFor(
            [dask, "worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard"],
            tmp_path / "worker.log", r"Starting established connection")
        processes.append(worker)
        with DaskExecutor(address=address) as executor:
            executor.client.wait_for_workers(2, timeout=60)
            RunCampaign(_SmallCampaign(), tmp_path / "out", executor)
        records = ReadRecords(tmp_path / "out" / RESULTS_NAME)
        assert _Deterministic(records) == sequential
        assert len({r["timing"]["pid"] for r in records}) == 2
    finally:
        for process in reversed(processes):
            process.terminate()
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()


def _KillTheFirstAttempt(marker: str, index: int, task):
    """RunOne, except that the worker running run ``index`` for the first time kills itself
    (SIGKILL: no cleanup, as a crashed or killed machine), leaving its pid in ``marker``."""
    if task.index == index and not os.path.exists(marker):
        with open(marker, "w") as f:
            f.write(str(os.getpid()))
        os.kill(os.getpid(), signal.SIGKILL)
    return RunOne(task)


@pytest.mark.parametrize("executor", ["dask", "processes"])
def test_a_killed_worker_loses_only_its_run_which_is_retried(sequential, tmp_path, executor):
    marker = tmp_path / "killed"
    run = functools.partial(_KillTheFirstAttempt, str(marker), 2)
    make = (lambda: DaskExecutor(workers=2)) if executor == "dask" else (
        lambda: ProcessExecutor(2))
    with make() as pool:
        info = RunCampaign(_SmallCampaign(), tmp_path / "out", pool, run=run)
    killed_pid = int(marker.read_text())
    records = ReadRecords(tmp_path / "out" / RESULTS_NAME)
    assert info["ran"] == 6 and len(records) == 6
    assert sorted(r["index"] for r in records) == list(range(6))  # each run once
    assert _Deterministic(records) == sequential  # nothing lost, nothing changed
    rerun = next(r for r in records if r["index"] == 2)
    assert rerun["timing"]["pid"] != killed_pid  # run 2 finished on another worker
    with pytest.raises(ProcessLookupError):
        os.kill(killed_pid, 0)  # that worker is gone (it may have finished runs before)


def _KillEveryTime(index: int, task):
    if task.index == index:
        os.kill(os.getpid(), signal.SIGKILL)
    return RunOne(task)


def test_a_run_that_kills_every_worker_is_recorded_as_lost(tmp_path):
    campaign = _SmallCampaign(samples=1)
    with ProcessExecutor(2, retries=1) as executor:
        RunCampaign(campaign, tmp_path, executor, run=functools.partial(_KillEveryTime, 0))
    records = {r["index"]: r for r in ReadRecords(tmp_path / RESULTS_NAME)}
    assert records[0]["failure"]["kind"] == "worker_lost"
    assert "died 2 times" in records[0]["failure"]["message"]
    assert records[1]["status"] == "ok"


# ---- resuming --------------------------------------------------------------------------------


class _InterruptError(Exception):
    pass


def test_an_interrupted_campaign_resumes_and_skips_finished_runs(sequential, tmp_path):
    campaign = _SmallCampaign()

    def StopAfterTwo(done, total, record):
        if record is not None and done == 2:
            raise _InterruptError

    with pytest.raises(_InterruptError):
        RunCampaign(campaign, tmp_path, progress=StopAfterTwo)
    assert len(ReadRecords(tmp_path / RESULTS_NAME)) == 2
    # An interruption in the middle of writing a line leaves half a line: dropped on resume.
    with (tmp_path / RESULTS_NAME).open("a") as f:
        f.write('{"index": 5, "status": "o')
    ran = []
    info = RunCampaign(campaign, tmp_path, run=lambda task: ran.append(task.index) or RunOne(
        task))
    assert info["skipped"] == 2 and info["ran"] == 4
    assert sorted(ran) == [2, 3, 4, 5]
    assert _Deterministic(ReadRecords(tmp_path / RESULTS_NAME)) == sequential
    # Done: running again runs nothing.
    assert RunCampaign(campaign, tmp_path)["ran"] == 0


def test_a_folder_of_another_campaign_is_refused(tmp_path):
    RunCampaign(_SmallCampaign(), tmp_path, indices=[0])
    with pytest.raises(ValueError, match="holds the results of another campaign"):
        RunCampaign(_SmallCampaign(seed=99), tmp_path)
    info = RunCampaign(_SmallCampaign(seed=99), tmp_path, restart=True, indices=[1])
    assert info["skipped"] == 0
    assert [r["index"] for r in ReadRecords(tmp_path / RESULTS_NAME)] == [1]


# ---- analyses --------------------------------------------------------------------------------


def test_tables_worst_runs_and_the_report(tmp_path):
    campaign = _SmallCampaign(criteria=Criteria(position_tolerance=0.05, angle_tolerance=0.05,
                                                settle_by=0.9))
    RunCampaign(campaign, tmp_path / "out")
    results = LoadResults(tmp_path / "out" / RESULTS_NAME)  # one line, from the file
    assert len(results) == 6 and LoadResults(tmp_path / "out").records == results.records
    success = results.Column("success")
    table = results.Table("controller_mass_scale")
    np.testing.assert_array_equal(table.x_centers, [0.8, 1.2])
    np.testing.assert_array_equal(table.counts, [[3, 3]])
    np.testing.assert_allclose(table.values, [[success[:3].mean(), success[3:].mean()]])
    tail = results.Column("tail_position_error")
    quantile = results.Table("controller_mass_scale", value="tail_position_error",
                             quantile=0.5)
    np.testing.assert_allclose(quantile.values, [[np.median(tail[:3]), np.median(tail[3:])]])
    two = results.Table("controller_mass_scale", "initial_task_error[0]", bins=2)
    assert two.values.shape == (2, 2) and two.counts.sum() == 6
    np.testing.assert_array_equal(results.Column("peak_tau[0]"),
                                  [r["peak_tau"][0] for r in results.records])
    worst = results.Worst("tail_position_error", 2)
    assert [r["tail_position_error"] for r in worst] == sorted(tail, reverse=True)[:2]
    report = WriteReport(results, tmp_path / "report")
    assert report["runs"] == 6 and report["success_rate"] == results.SuccessRate()
    for name in ("success.png", "tail_position_error_q95.png", "hist_tail_position_error.png",
                 "report.json"):
        assert (tmp_path / "report" / name).stat().st_size > 1000
    # Each worst run reruns alone from its scenario file, to the same numbers.
    entry = report["worst"][0]
    scenario = LoadScenario(entry["scenario_file"])
    assert scenario == results.Scenario(entry["index"])
    rerun = scenario.Run()
    e = np.max(np.linalg.norm(rerun.posture_error[rerun.times >= 0.9 * (1 - 1e-12), :2],
                              axis=1))
    assert e == entry["tail_position_error"]


# ---- the command line ------------------------------------------------------------------------


def _Cli(argv, cwd):
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    return subprocess.run([sys.executable, "-m", "mm_drake.cli", *argv], capture_output=True,
                          text=True, timeout=300, env=env, cwd=cwd)


def test_the_campaign_command_runs_reports_and_resumes(sequential, tmp_path):
    config = _SmallCampaign().Save(tmp_path / "small.toml")
    proc = _Cli(["campaign", str(config), "--workers", "2", "--out", "res", "--no-progress"],
                cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert "6 runs, seed 7, on 2 local worker processes" in proc.stdout
    assert "success rate" in proc.stdout
    records = ReadRecords(tmp_path / "res" / RESULTS_NAME)
    assert _Deterministic(records) == sequential
    report = json.loads((tmp_path / "res" / "report.json").read_text())
    assert report["runs"] == 6
    worst = report["worst"][0]["scenario_file"]
    # Again: everything is done, nothing runs.
    proc = _Cli(["campaign", str(config), "--out", "res", "--no-progress"], cwd=tmp_path)
    assert proc.returncode == 0 and "resuming: 6 of 6 runs already done" in proc.stdout
    assert "ran 0 runs" in proc.stdout
    # The worst run, alone, from its file.
    proc = _Cli(["simulate", "--scenario", worst, "--no-progress", "--no-figures", "--out",
                 "worst_run"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((tmp_path / "worst_run" / "summary.json").read_text())
    record = next(r for r in records if r["index"] == report["worst"][0]["index"])
    assert summary["final_error"] == record["final_error"]


def test_the_campaign_command_interrupted_resumes(tmp_path):
    """Ctrl-C (SIGINT) in the middle of a campaign: one line, status 130, the finished runs
    kept; the same command again runs only the others."""
    import time

    # 24 runs of 10 s (~0.03-0.3 s each): after the third, enough are left for the interrupt to
    # come while they run, even compiled on a fast drake.
    campaign = _SmallCampaign(scenario=_Base(duration=10.0), samples=12)
    config = campaign.Save(tmp_path / "c.yaml")
    assert _Cli(["campaign", str(config), "--runs", "1", "--out", "res", "--no-progress"],
                cwd=tmp_path).returncode == 0
    results = tmp_path / "res" / RESULTS_NAME
    assert len(ReadRecords(results)) == 1
    proc = subprocess.Popen([sys.executable, "-m", "mm_drake.cli", "campaign", str(config),
                             "--out", "res", "--no-progress"], cwd=tmp_path,
                            env={**os.environ, "PYTHONPATH": str(REPO)},
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while len(ReadRecords(results)) < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    done = len(ReadRecords(results))
    assert proc.returncode == 130, (stderr, [
        (r["index"], r["status"], (r.get("failure") or {}).get("message", "")[:80])
        for r in ReadRecords(results)])
    assert stderr.splitlines() == [f"mm-drake campaign: interrupted: {done} of 24 runs are in "
                                   f"res/runs.jsonl; run the same command again to resume"]
    assert 3 <= done < 24
    proc = _Cli(["campaign", str(config), "--out", "res", "--no-progress"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert f"resuming: {done} of 24 runs already done" in proc.stdout
    assert f"ran {24 - done} runs" in proc.stdout
    records = ReadRecords(results)
    assert sorted(r["index"] for r in records) == list(range(24))
    assert _Deterministic(records) == _Deterministic(RunOne(campaign.Task(i)) for i in range(24))


def test_simulate_scenario_options_replace_the_files_fields(tmp_path):
    path = _Base(duration=2.0).Save(tmp_path / "s.yaml")
    proc = _Cli(["simulate", "--scenario", str(path), "--duration", "0.5", "--no-progress",
                 "--no-figures", "--out", "o"], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "o" / "summary.json").read_text())["duration"] == 0.5
    proc = _Cli(["simulate", "--scenario", str(path), "--trajectory", "circle"], cwd=tmp_path)
    assert proc.returncode == 2
    assert proc.stderr.startswith("mm-drake simulate: error: --trajectory cannot be combined "
                                  "with --scenario")


@pytest.mark.parametrize("argv, message", [
    (["campaign", "missing.toml"], "campaign file 'missing.toml' does not exist"),
    (["campaign", "bad.toml"], "field 'scenario.duration' must be > 0 s"),
    (["campaign", "good.toml", "--scheduler", "tcp://h:1", "--workers", "2"],
     "--workers sizes a local cluster"),
    (["campaign", "good.toml", "--workers", "0"], "expected a whole number >= 1"),
    (["simulate", "--scenario", "bad.toml"], "scenario file"),
])
def test_campaign_command_errors_are_one_line(tmp_path, argv, message):
    (tmp_path / "bad.toml").write_text(_GOOD.replace("duration = 1.0", "duration = -1.0"))
    (tmp_path / "good.toml").write_text(_GOOD)
    proc = _Cli(argv, cwd=tmp_path)
    assert proc.returncode == 2
    lines = proc.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mm-drake {argv[0]}: error: "), proc.stderr
    assert message in proc.stderr, proc.stderr


def test_a_campaign_of_qp_runs_records_what_the_qp_kept(robot):
    """A campaign whose scenario names the QP controller: each record says which controller
    ran and how often each constraint group was active, as the run's own records give it."""
    from mm_drake.systems.run_metrics import QpSummary

    base = replace(_Base(duration=0.5), controller="qp")
    campaign = Campaign(name="qp", scenario=base, seed=3, samples=2,
                        vary={"initial_task_error[0]": Uniform(-0.1, 0.1)},
                        criteria=Criteria(position_tolerance=0.5, angle_tolerance=0.5))
    record = RunOne(campaign.Task(0))
    assert record["status"] == "ok", record["failure"]
    assert record["controller"] == "qp"
    result = campaign.Scenario(0).Run(robot)
    expected = json.loads(json.dumps(QpSummary(result)))
    assert record["qp"]["active_fraction"] == expected["active_fraction"]
    assert record["qp"]["steps"] == expected["steps"] == 500
    assert record["peak_tau"] == np.max(np.abs(result.tau), axis=0).tolist()
