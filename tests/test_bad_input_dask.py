"""The Dask executor's bad input: a scheduler address where nothing listens (it took 20 s to
fail), one where something listens that is not a scheduler (a web server: Dask's client waited
past its own timeout, or read the reply as a frame size and raised MemoryError), malformed
addresses; the runs submitted a window at a time (not every run of a campaign at once); and the
one known message of a LocalCluster's shutdown quieted, and nothing else. One LocalCluster for
the module.
"""

import logging
import socket
import time

import pytest

from mm_drake.campaigns import Campaign, DaskExecutor, RunCampaign, Uniform
from mm_drake.campaigns import executors as E
from mm_drake.campaigns.runner import RESULTS_NAME, ReadRecords

pytest.importorskip("dask.distributed")


def _FreePort() -> int:
    """A port on the loopback where nothing listens (bound, then released)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_scheduler_address_with_nothing_listening_fails_at_once():
    address = f"tcp://127.0.0.1:{_FreePort()}"
    start = time.perf_counter()
    with pytest.raises(ValueError) as info:
        DaskExecutor(address=address)
    elapsed = time.perf_counter() - start
    assert str(info.value) == (
        f"cannot connect to the Dask scheduler at {address!r}: nothing listens on that port "
        "(connection refused) (start it with 'dask scheduler' and workers with 'dask worker "
        "ADDRESS')")
    assert elapsed < 2.0, elapsed  # was 20 s (Dask's client retrying for its whole timeout)


def test_an_address_that_answers_but_is_not_a_scheduler(monkeypatch):
    """A socket that accepts connections (the kernel completes them) and never speaks, as a web
    server waiting for a request: refused after CONNECT_TIMEOUT (shortened here)."""
    monkeypatch.setattr(E, "CONNECT_TIMEOUT", 0.3)
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen(4)
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        start = time.perf_counter()
        with pytest.raises(ValueError, match=(
                rf"cannot connect to the Dask scheduler at '{address}': 127\.0\.0\.1:\d+ accepts "
                r"connections but said nothing within 0\.3 s, which a Dask scheduler does not; "
                r"is it the scheduler's address \(default port 8786, not the dashboard's "
                r"8787\)\?")):
            DaskExecutor(address=address)
        assert time.perf_counter() - start < 2.0


@pytest.mark.parametrize("address, message", [
    ("http://host:8786", "'http://host:8786' is not a scheduler address such as "
                         "'tcp://host:8786': unknown protocol 'http'; Dask's are ["),
    ("tcp://127.0.0.1:99999", "'tcp://127.0.0.1:99999': the port must be in 1..65535; got "
                              "99999"),
    ("tcp://127.0.0.1:port", "'tcp://127.0.0.1:port' is not a scheduler address such as "
                             "'tcp://host:8786'"),
    ("tcp://no-such-host.invalid:8786", "the host 'no-such-host.invalid' is not known"),
    (8786, "the scheduler's address must be a string such as 'tcp://host:8786'; got 8786"),
])
def test_malformed_scheduler_addresses(address, message):
    start = time.perf_counter()
    with pytest.raises(ValueError) as info:
        DaskExecutor(address=address)
    assert message in str(info.value)
    assert time.perf_counter() - start < 2.0


def test_executor_arguments_that_do_not_go_together():
    with pytest.raises(ValueError, match="client must be a dask.distributed.Client; got str"):
        DaskExecutor(client="tcp://127.0.0.1:8786")
    with pytest.raises(ValueError, match="max_in_flight must be a whole number >= 1; got 0"):
        DaskExecutor(address="tcp://127.0.0.1:1", max_in_flight=0)


# ---- one LocalCluster -------------------------------------------------------------------------

@pytest.fixture(scope="module")
def cluster():
    executor = DaskExecutor(workers=2, max_in_flight=3)
    yield executor
    executor.close()


def _Record(task):
    return {"index": task.index, "seed": task.seed, "parameters": dict(task.parameters),
            "status": "ok", "success": True, "failed_criteria": [], "failure": None,
            "peak_tau": [float("inf")], "scenario": None, "timing": {}}


def _Campaign(samples):
    from dataclasses import replace

    from mm_drake.scenarios.paper_example import PAPER_EXAMPLE

    scenario = replace(PAPER_EXAMPLE, duration=1.0, initial_task_error=(0.0, 0.0, 0.0))
    return Campaign(scenario=scenario, samples=samples,
                    vary={"initial_task_error[0]": Uniform(-0.1, 0.1)})


def test_runs_are_submitted_a_window_at_a_time(cluster):
    """An endless stream of tasks: at most max_in_flight (3) are submitted ahead of the
    records taken."""
    campaign = _Campaign(10)
    taken = []

    def Tasks():
        index = 0
        while True:
            taken.append(index)
            yield campaign.Task(index % len(campaign))
            index += 1

    stream = cluster.Map(_Record, Tasks())
    records = [next(stream)[1] for _ in range(5)]
    stream.close()
    assert len({r["index"] for r in records}) == 5
    assert len(taken) <= 3 + 5, taken  # submitting them all would never end


def test_a_campaign_on_the_cluster_writes_strict_records(cluster, tmp_path):
    info = RunCampaign(_Campaign(4), tmp_path, cluster, run=_Record)
    assert info["ran"] == 4
    lines = (tmp_path / RESULTS_NAME).read_text().splitlines()
    assert all("Infinity" not in line for line in lines)
    assert [r["peak_tau"] for r in ReadRecords(tmp_path / RESULTS_NAME)] == [[None]] * 4


def _LogAndSee():
    """In a worker: which of two ERROR records its distributed.worker logger lets through."""
    logger = logging.getLogger("distributed.worker")
    shown = []
    for message in (E._SHUTDOWN_HEARTBEAT_MESSAGE + ".", "Some other error"):
        record = logger.makeRecord(logger.name, logging.ERROR, __file__, 0, message, (), None)
        shown.append(bool(logger.filter(record)))
    return shown


def test_only_the_shutdown_heartbeat_message_is_quieted(cluster):
    """What close() installs in each worker before the cluster shuts down: the heartbeat
    failure of a closing scheduler is dropped, any other error still shows. (The race itself
    is rare: 2 of 80 shutdowns of a loaded machine printed it before, 0 of 80 after.)"""
    before = cluster.client.run(_LogAndSee)
    assert list(before.values()) == [[True, True]] * 2
    cluster.client.run(E._QuietShutdownHeartbeat)
    cluster.client.run(E._QuietShutdownHeartbeat)  # once is enough: not installed twice
    after = cluster.client.run(_LogAndSee)
    assert list(after.values()) == [[False, True]] * 2
    counts = cluster.client.run(lambda: len(logging.getLogger("distributed.worker").filters))
    assert set(counts.values()) == {1}
