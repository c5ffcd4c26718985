"""Where a campaign's runs execute: one after the other in this process, in local worker
processes, or on a Dask cluster.

Every executor has ``Map(function, tasks)``: a generator of ``(task, record)`` pairs in the
order the runs FINISH (``function(task)`` is the record; a campaign's records are put back in
index order when read). Closing the generator early (an interrupted campaign) stops the
workers. The results do not depend on the executor: each run depends only on its task.

- :class:`SequentialExecutor` (the default): here, in order.
- :class:`ProcessExecutor` ``(workers)``: spawned local processes (each builds its robots
  once), one pipe each. A worker process that dies (killed, out of memory) loses only its run
  in flight: a new process takes its place and the run is submitted again, at most ``retries``
  more times (then recorded as failed, kind ``"worker_lost"``).
- :class:`DaskExecutor` ``(address=None, workers=None)``: a ``dask.distributed.Client`` on a
  ``LocalCluster`` of ``workers`` single-threaded worker processes (the default), or on the
  scheduler at ``address`` of a real cluster. On other machines, start the scheduler and the
  workers with the two commands::

      dask scheduler                                   # prints its address, tcp://HOST:8786
      dask worker tcp://HOST:8786 --nworkers 2 --nthreads 1   # on each worker machine

  (every worker machine needs this package installed, ``pip install 'mm_drake[cluster]'``) and
  run ``mm-drake campaign CONFIG --scheduler tcp://HOST:8786``. The scheduler reruns a task
  whose worker died on another worker (up to its ``distributed.scheduler.allowed-failures``,
  3 by default; then the run is recorded as ``"worker_lost"``). An address where nothing
  listens fails at once, before the campaign starts (a TCP connection is tried first, within
  :data:`CONNECT_TIMEOUT`), with the address and the reason.

Every executor takes the tasks one at a time as workers become free (at most
:data:`MAX_IN_FLIGHT` submitted ahead on a Dask cluster), so a campaign of millions of runs never
holds all of them in memory.
"""

from __future__ import annotations

import collections
import logging
import os
import socket
import uuid
from collections.abc import Callable, Iterable, Iterator
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from dask.distributed import Client

    from mm_drake.campaigns.campaign import RunTask

__all__ = ["DaskExecutor", "Executor", "MakeExecutor", "ProcessExecutor", "SequentialExecutor"]

#: How many times a run in flight on a worker that died is submitted again (processes).
DEFAULT_RETRIES = 2
#: Runs after which a local worker process is replaced by a fresh one. Each closed loop built
#: keeps about 0.5 MB that Python's garbage collector does not return (the Python systems and
#: Drake's C++ diagram hold each other; measured with drake 1.51 for the paper's robot): 500
#: runs leave a worker some 250 MB larger, and a new process costs about a second.
DEFAULT_RUNS_PER_WORKER = 500
#: Seconds a TCP connection to a Dask scheduler's address may take before the address is refused
#: (a scheduler on a network answers within milliseconds; Dask's own default waits 30 s).
CONNECT_TIMEOUT = 3.0
#: Seconds the Dask client may then take to greet the scheduler (beyond the TCP connection).
CLIENT_TIMEOUT = 10.0
#: Runs a DaskExecutor submits ahead of those finished: enough to keep a cluster of hundreds of
#: workers busy, few enough that a campaign of millions of runs keeps only these in memory.
MAX_IN_FLIGHT = 1000


def _WorkerLost(task, message) -> dict:
    return {"index": task.index, "seed": task.seed, "parameters": dict(task.parameters),
            "status": "failed", "success": False, "failed_criteria": [],
            "failure": {"kind": "worker_lost", "type": "WorkerLost", "message": message},
            "scenario": None, "timing": {}}


class Executor:
    """The interface (see the module docstring)."""

    #: A short description for progress messages.
    description = "executor"

    def Map(self, function: Callable[[RunTask], dict],
            tasks: Iterable[RunTask]) -> Iterator[tuple[RunTask, dict]]:
        """Runs ``function`` on each task and yields ``(task, record)`` as runs finish."""
        raise NotImplementedError(f"{type(self).__name__} must implement Map(function, tasks) "
                                  "(the Executor interface, see mm_drake.campaigns.executors)")

    def close(self) -> None:
        """Releases the workers (a no-op where there are none)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class SequentialExecutor(Executor):
    """The runs one after the other, in this process."""

    description = "sequential (this process)"

    def Map(self, function: Callable[[RunTask], dict],
            tasks: Iterable[RunTask]) -> Iterator[tuple[RunTask, dict]]:
        for task in tasks:
            yield task, function(task)


def _CheckWorkers(workers, what, name="workers"):
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"{what}: {name} must be a whole number >= 1; got {workers!r}")
    return workers


#: Local worker processes per core at most: beyond the cores they only share them, and each
#: holds its own robots and generated code (some 200 MB for TIAGo).
MAX_WORKERS_PER_CORE = 4


def _CheckLocalWorkers(workers, what):
    """``workers`` local processes, refused beyond :data:`MAX_WORKERS_PER_CORE` per core (a
    typo such as 1000 would start a thousand processes and exhaust the memory)."""
    _CheckWorkers(workers, what)
    cores = os.cpu_count() or 1
    if workers > MAX_WORKERS_PER_CORE * cores:
        raise ValueError(f"{what}: {workers} worker processes on this machine's {cores} cores "
                         f"is more than {MAX_WORKERS_PER_CORE} per core (each holds its own "
                         "robots; beyond the cores they only share them); for more, use a "
                         "cluster (--scheduler tcp://HOST:8786)")
    return workers


def _WorkerMain(connection, function):
    """A worker process: runs each task it receives and sends back ``("ok", record)`` (or
    ``("error", text)`` if ``function`` raised), until it receives None."""
    while True:
        try:
            task = connection.recv()
        except EOFError:
            return
        if task is None:
            return
        try:
            reply = ("ok", function(task))
        except Exception as err:  # noqa: BLE001 - reported to the coordinator
            reply = ("error", f"{type(err).__name__}: {' '.join(str(err).split())}")
        connection.send(reply)


class _Worker:
    """One spawned worker process and the pipe to it."""

    def __init__(self, context, function):
        self.connection, child = context.Pipe()
        self.process = context.Process(target=_WorkerMain, args=(child, function), daemon=True)
        self.process.start()
        child.close()
        self.task = None
        self.runs = 0

    def Stop(self):
        """Ends the process: asks an idle one to stop, kills a busy one (an interrupted
        campaign does not wait for its runs in flight)."""
        if self.task is None and self.process.is_alive():
            try:
                self.connection.send(None)
            except (OSError, ValueError):
                pass
            self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.connection.close()


class ProcessExecutor(Executor):
    """Local worker processes, ``workers`` of them (spawned: each builds its robots once).

    Python's ``concurrent.futures.ProcessPoolExecutor`` ends every worker when one dies
    (``BrokenProcessPool``), which would lose the other workers' runs in flight too; this pool
    keeps one pipe per worker instead, so that a worker that dies loses only its own run: a new
    worker takes its place and the run is submitted again, at most ``retries`` more times (then
    it is recorded as failed, kind ``"worker_lost"``). A worker is replaced by a fresh process
    after ``runs_per_worker`` runs (None: never; see :data:`DEFAULT_RUNS_PER_WORKER`)."""

    def __init__(self, workers: int, retries: int = DEFAULT_RETRIES,
                 runs_per_worker: int | None = DEFAULT_RUNS_PER_WORKER) -> None:
        self.workers = _CheckLocalWorkers(workers, "ProcessExecutor")
        if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
            raise ValueError(f"ProcessExecutor: retries must be a whole number >= 0; got "
                             f"{retries!r}")
        self.retries = retries
        if runs_per_worker is not None:
            _CheckWorkers(runs_per_worker, "ProcessExecutor", "runs_per_worker")
        self.runs_per_worker = runs_per_worker
        self.description = f"{workers} local worker process{'es' if workers > 1 else ''}"

    def Map(self, function: Callable[[RunTask], dict],
            tasks: Iterable[RunTask]) -> Iterator[tuple[RunTask, dict]]:
        from multiprocessing import get_context
        from multiprocessing.connection import wait

        context = get_context("spawn")
        queue = _Lookahead(tasks)  # taken one at a time, in the order given
        attempts = {}
        workers = [_Worker(context, function) for _ in range(queue.Count(self.workers))]
        try:
            def Feed(worker):
                worker.task = queue.Next()
                if worker.task is not None:
                    try:
                        worker.connection.send(worker.task)
                    except (OSError, ValueError):
                        pass  # the worker died: its sentinel says so on the next wait

            for worker in workers:
                Feed(worker)
            while any(w.task is not None for w in workers):
                busy = [w for w in workers if w.task is not None]
                ready = set(wait([w.connection for w in busy] + [w.process.sentinel
                                                                 for w in busy]))
                for index, worker in enumerate(list(workers)):
                    task = worker.task
                    if task is None:
                        continue
                    if worker.connection in ready:
                        try:
                            status, value = worker.connection.recv()
                        except (EOFError, OSError):
                            pass  # died while answering: handled as a death below
                        else:
                            worker.runs += 1
                            if self.runs_per_worker and worker.runs >= self.runs_per_worker \
                                    and queue.More():
                                worker.task = None
                                worker.Stop()  # a fresh process: see DEFAULT_RUNS_PER_WORKER
                                worker = workers[index] = _Worker(context, function)
                            Feed(worker)
                            yield task, (value if status == "ok" else _Failed(task, value))
                            continue
                    elif worker.process.sentinel not in ready:
                        continue
                    # The worker died with the task in flight: a new worker reruns it.
                    attempts[task.index] = attempts.get(task.index, 0) + 1
                    worker.task = None
                    worker.Stop()
                    exitcode = worker.process.exitcode
                    replacement = workers[index] = _Worker(context, function)
                    if attempts[task.index] > self.retries:
                        Feed(replacement)
                        yield task, _WorkerLost(
                            task, f"the worker process running it died {attempts[task.index]}"
                                  f" times (last exit code {exitcode})")
                    else:
                        replacement.task = task
                        replacement.connection.send(task)
        finally:
            for worker in workers:
                worker.Stop()


class _Lookahead:
    """An iterator of tasks taken one at a time, with a look at the next few (a small buffer,
    never the whole iterator)."""

    def __init__(self, tasks):
        self._tasks = iter(tasks)
        self._buffer = collections.deque()

    def _Fill(self, count):
        while len(self._buffer) < count:
            task = next(self._tasks, None)
            if task is None:
                return
            self._buffer.append(task)

    def More(self) -> bool:
        """Whether another task follows."""
        self._Fill(1)
        return bool(self._buffer)

    def Next(self):
        """The next task, or None after the last."""
        self._Fill(1)
        return self._buffer.popleft() if self._buffer else None

    def Count(self, most: int) -> int:
        """min(most, the tasks left), looking at no more than ``most`` of them."""
        self._Fill(most)
        return min(most, len(self._buffer))


def _Failed(task, message) -> dict:
    record = _WorkerLost(task, message)
    record["failure"]["kind"] = "exception"
    record["failure"]["type"] = message.split(":", 1)[0]
    return record


#: The one message known to follow a LocalCluster's normal shutdown: a worker whose heartbeat
#: was in flight when the scheduler closed logs it, with a traceback of ~30 lines (dask
#: distributed's worker.py, ``Worker.heartbeat``; seen under load, ~1 shutdown in 10).
_SHUTDOWN_HEARTBEAT_MESSAGE = "Failed to communicate with scheduler during heartbeat"


class _DropShutdownHeartbeat(logging.Filter):
    """Drops :data:`_SHUTDOWN_HEARTBEAT_MESSAGE`, nothing else (installed in each worker
    process just before its cluster shuts down)."""

    def filter(self, record: logging.LogRecord) -> bool:
        return not str(record.msg).startswith(_SHUTDOWN_HEARTBEAT_MESSAGE)


def _QuietShutdownHeartbeat() -> None:
    """Runs in a worker process (``Client.run``): its logger stops printing the heartbeat
    failure of a scheduler that is shutting down."""
    logger = logging.getLogger("distributed.worker")
    if not any(isinstance(f, _DropShutdownHeartbeat) for f in logger.filters):
        logger.addFilter(_DropShutdownHeartbeat())


def _CheckSchedulerAddress(address: object) -> str:
    """``address`` checked before Dask is asked to connect: a string Dask parses and, for the
    TCP-based protocols, a host that resolves and a port where something accepts a TCP
    connection within :data:`CONNECT_TIMEOUT` (Dask's own client would retry for its whole
    timeout)."""
    from distributed.comm.addressing import parse_address, parse_host_port

    hint = "(start it with 'dask scheduler' and workers with 'dask worker ADDRESS')"
    if not isinstance(address, str) or not address.strip():
        raise ValueError(f"DaskExecutor: the scheduler's address must be a string such as "
                         f"'tcp://host:8786'; got {address!r}")
    address = address.strip()
    try:
        scheme, location = parse_address(address)
    except ValueError as err:
        raise ValueError(f"DaskExecutor: {address!r} is not a scheduler address such as "
                         f"'tcp://host:8786': {err}") from None
    from distributed.comm.registry import backends

    if scheme not in backends:
        raise ValueError(f"DaskExecutor: {address!r} is not a scheduler address such as "
                         f"'tcp://host:8786': unknown protocol {scheme!r}; Dask's are "
                         f"{sorted(backends)}")
    if scheme not in ("tcp", "tls", "ws", "wss"):
        return address  # inproc://, ucx://: no TCP port to try
    try:
        host, port = parse_host_port(location, default_port=8786)
        port = int(port)
    except ValueError as err:
        raise ValueError(f"DaskExecutor: {address!r} is not a scheduler address such as "
                         f"'tcp://host:8786': {err}") from None
    if not 0 < port < 65536:
        raise ValueError(f"DaskExecutor: {address!r}: the port must be in 1..65535; got {port}")
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT) as probe:
            if scheme == "tcp":
                # A Dask scheduler greets first (its side of the handshake); a web server (a
                # dashboard) or a proxy waits for a request, and Dask's client would then
                # wait past its own timeout.
                try:
                    greeting = probe.recv(8)
                except (socket.timeout, TimeoutError):
                    greeting = None
                if not greeting:
                    silence = ("closed the connection" if greeting == b"" else
                               f"said nothing within {CONNECT_TIMEOUT:g} s")
                    raise ValueError(
                        f"cannot connect to the Dask scheduler at {address!r}: {host}:{port} "
                        f"accepts connections but {silence}, which a Dask scheduler does not; "
                        "is it the scheduler's address (default port 8786, not the "
                        f"dashboard's 8787)? {hint}")
    except socket.gaierror as err:
        raise ValueError(f"cannot connect to the Dask scheduler at {address!r}: the host "
                         f"{host!r} is not known ({err.strerror}) {hint}") from None
    except (socket.timeout, TimeoutError):
        raise ValueError(f"cannot connect to the Dask scheduler at {address!r}: no answer from "
                         f"{host}:{port} within {CONNECT_TIMEOUT:g} s (a firewall, or a host "
                         f"that is down) {hint}") from None
    except OSError as err:
        reason = err.strerror or type(err).__name__
        if isinstance(err, ConnectionRefusedError):
            reason = "nothing listens on that port (connection refused)"
        raise ValueError(f"cannot connect to the Dask scheduler at {address!r}: {reason} "
                         f"{hint}") from None
    return address


class DaskExecutor(Executor):
    """A Dask cluster: a new ``LocalCluster`` of ``workers`` single-threaded processes
    (``address=None``), or the scheduler at ``address`` (``"tcp://host:8786"``; checked at
    once, see the module docstring), or an existing ``client``. At most ``max_in_flight``
    runs are submitted ahead of those finished (:data:`MAX_IN_FLIGHT`)."""

    def __init__(self, address: str | None = None, workers: int | None = None,
                 client: Client | None = None, *, max_in_flight: int = MAX_IN_FLIGHT) -> None:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ValueError("the Dask executor needs dask.distributed: pip install "
                             "'mm_drake[cluster]' (or 'dask[distributed]')") from None
        self.max_in_flight = _CheckWorkers(max_in_flight, "DaskExecutor", "max_in_flight")
        self._cluster = None
        self._own_client = client is None
        if client is not None:
            if not isinstance(client, Client):
                raise ValueError(f"DaskExecutor: client must be a dask.distributed.Client; got "
                                 f"{type(client).__name__}")
            if address is not None or workers is not None:
                raise ValueError("DaskExecutor: give a client, or an address, or workers (a "
                                 "LocalCluster's size), not several")
            self.client = client
            self.description = f"Dask cluster at {client.scheduler.address}"
        elif address is None:
            workers = _CheckLocalWorkers(
                workers if workers is not None else (os.cpu_count() or 1), "DaskExecutor")
            self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                         processes=True, dashboard_address=None,
                                         silence_logs=logging.ERROR)
            self.client = Client(self._cluster)
            self.description = f"Dask LocalCluster of {workers} worker processes"
        else:
            if workers is not None:
                raise ValueError("DaskExecutor: workers sizes a LocalCluster; a cluster at an "
                                 "address has the workers started on its machines")
            address = _CheckSchedulerAddress(address)
            try:
                self.client = Client(address, timeout=f"{CLIENT_TIMEOUT:g}s")
            except (Exception, MemoryError) as err:  # noqa: BLE001 - see below
                # Something answered the TCP connection but not as a scheduler: e.g. a web
                # server (a scheduler's dashboard, port 8787), whose reply Dask reads as a
                # frame size (a MemoryError) or never completes (a timeout).
                raise ValueError(f"cannot connect to the Dask scheduler at {address!r}: it "
                                 f"accepts connections but did not answer as a Dask scheduler "
                                 f"within {CLIENT_TIMEOUT:g} s ({type(err).__name__}: "
                                 f"{' '.join(str(err).split())[:200]}); is it the scheduler's "
                                 "address (default port 8786, not the dashboard's 8787)?") from None
            self.description = f"Dask cluster at {address}"

    def Map(self, function: Callable[[RunTask], dict],
            tasks: Iterable[RunTask]) -> Iterator[tuple[RunTask, dict]]:
        from dask.distributed import as_completed

        tasks = iter(tasks)
        futures = {}
        finished = as_completed()
        batch = uuid.uuid4().hex[:12]  # keys unique to this call: no result of another reused

        def Submit() -> bool:
            task = next(tasks, None)
            if task is None:
                return False
            future = self.client.submit(function, task, key=f"mm-drake-run-{task.index}-{batch}",
                                        pure=False)
            futures[future.key] = (future, task)
            finished.add(future)
            return True

        while len(futures) < self.max_in_flight and Submit():
            pass
        try:
            for future in finished:
                _, task = futures.pop(future.key)
                try:
                    record = future.result()
                except Exception as err:  # noqa: BLE001 - KilledWorker and the like
                    record = _WorkerLost(task, f"{type(err).__name__}: "
                                               f"{' '.join(str(err).split())}")
                future.release()
                Submit()
                yield task, record
        finally:
            for future, _ in futures.values():
                if not future.done():
                    future.cancel()

    def close(self) -> None:
        if self._cluster is not None:
            # The workers of a LocalCluster shut down with its scheduler: quiet the one known
            # message of that race in each (and nothing else).
            try:
                self.client.run(_QuietShutdownHeartbeat)
            except Exception:  # noqa: BLE001 - a cluster that is already gone has nothing to say
                pass
        if self._own_client:
            self.client.close()
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def MakeExecutor(workers: int | None = None, scheduler: str | None = None) -> Executor:
    """The executor the command line's options name: none -> sequential; ``workers`` -> local
    processes; ``scheduler="local"`` -> a Dask LocalCluster of ``workers`` (default: the
    cores); another ``scheduler`` -> the Dask scheduler at that address."""
    if scheduler is None:
        return SequentialExecutor() if workers is None else ProcessExecutor(workers)
    if scheduler == "local":
        return DaskExecutor(workers=workers)
    return DaskExecutor(address=scheduler, workers=workers)
