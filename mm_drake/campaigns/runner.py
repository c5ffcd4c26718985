"""Running a campaign into a results folder, resumably.

:func:`RunCampaign` writes into its folder:

- ``campaign.json``: the campaign (its plain data), its fingerprint and its number of runs;
- ``runs.jsonl``: one JSON record per finished run (JSON Lines), appended and flushed as each
  run finishes, in the order they finish. Open it in one line with
  :func:`~mm_drake.campaigns.results.LoadResults` (``LoadResults("out/runs.jsonl")``), or with
  pandas: ``pandas.read_json("out/runs.jsonl", lines=True)``.

Both are strict JSON (:func:`mm_drake.files.JsonText`): a metric that is not finite (NaN, ±inf)
is written as null.

Nothing is lost: a campaign started again on the same folder reads ``runs.jsonl``, skips the
runs already there (failed runs included: a failure is a result) and runs only the others; a
last line cut off by an interruption is dropped (and that run is run again). A folder holding
another campaign's results is refused (the fingerprints differ) unless ``restart=True``.

The runs are made one at a time, as the executor asks for them, so a campaign of millions of
runs holds only the runs in flight and the indices of the runs done in memory, never a list of
every run.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from mm_drake.campaigns.campaign import Campaign, RunTask
from mm_drake.campaigns.executors import Executor, SequentialExecutor
from mm_drake.campaigns.metrics import RunOne
from mm_drake.files import JsonText, OutputFolder, WriteJsonFile

__all__ = ["IterRecords", "MANIFEST_NAME", "RESULTS_NAME", "RunCampaign", "ReadRecords"]

MANIFEST_NAME = "campaign.json"
RESULTS_NAME = "runs.jsonl"


def _Lines(path: Path):
    """(line number, bytes) of every complete line of ``path``, read as a stream (a line after
    the last newline is unfinished and left out); then the byte offset where the complete lines
    end, as the generator's return value."""
    end = 0
    with path.open("rb") as f:
        for number, line in enumerate(f, start=1):
            if not line.endswith(b"\n"):
                break
            end += len(line)
            yield number, line
    return end


def IterRecords(path: str | os.PathLike[str], repair: bool = False) -> Iterator[dict]:
    """The records of a ``runs.jsonl`` file one at a time, in file order, read as a stream (a
    resumed campaign of millions of runs does not hold them all). A last line without its
    newline (cut off by an interruption) is left out, and with ``repair`` cut from the file once
    the others are read.

    Raises:
        ValueError: a line before the last that is not a JSON record (the message names the
            file and the line).
    """
    path = Path(path)
    if not path.exists():
        return
    lines = _Lines(path)
    while True:
        try:
            number, line = next(lines)
        except StopIteration as stop:
            end = stop.value
            break
        if not line.strip():
            continue
        try:
            record = json.loads(line)
        except json.JSONDecodeError as err:
            raise ValueError(f"results file {path}: line {number} is not a JSON record "
                             f"({err}); the file was changed by hand or another program") from None
        if not isinstance(record, dict) or "index" not in record or isinstance(
                record["index"], bool) or not isinstance(record["index"], int):
            raise ValueError(f"results file {path}: line {number} is not a run's record (a "
                             "JSON object with a whole-number \"index\")")
        yield record
    if repair and end < path.stat().st_size:
        with path.open("r+b") as f:
            f.truncate(end)


def ReadRecords(path: str | os.PathLike[str], repair: bool = False) -> list:
    """The records of a ``runs.jsonl`` file, in file order (:func:`IterRecords` as a list). A
    last line without its newline (cut off by an interruption) is left out, and with ``repair``
    cut from the file.

    Raises:
        ValueError: a line before the last that is not a JSON record (the message names the
            file and the line).
    """
    return list(IterRecords(path, repair))


def _Manifest(campaign: Campaign) -> dict:
    return {"fingerprint": campaign.Fingerprint(), "runs": len(campaign),
            "campaign": campaign.AsData()}


def _PrepareFolder(campaign: Campaign, out: Path, restart: bool) -> set:
    """The folder ready for ``campaign``; returns the indices of the runs already there."""
    out = OutputFolder(out, "results folder")
    manifest_path, results_path = out / MANIFEST_NAME, out / RESULTS_NAME
    manifest = _Manifest(campaign)
    if restart:
        for path in (results_path, manifest_path):
            if path.exists():
                path.unlink()
    if manifest_path.exists():
        try:
            old = json.loads(manifest_path.read_text())
            fingerprint, name = old["fingerprint"], old["campaign"]["name"]
        except (json.JSONDecodeError, OSError, KeyError, TypeError) as err:
            raise ValueError(f"{manifest_path}: not a campaign manifest ({err!r}); choose "
                             "another folder, or restart (which deletes its results)") from None
        if fingerprint != manifest["fingerprint"]:
            raise ValueError(
                f"{out} holds the results of another campaign ({name!r}, fingerprint "
                f"{fingerprint[:12]}; this one is {campaign.name!r}, "
                f"{manifest['fingerprint'][:12]}): choose another folder, or restart (which "
                "deletes its results)")
    else:
        if results_path.exists() and results_path.stat().st_size:
            raise ValueError(f"{results_path} exists without its {MANIFEST_NAME}: choose "
                             "another folder, or restart (which deletes it)")
        WriteJsonFile(manifest_path, manifest, "campaign manifest", indent=1)
    done = set()
    for record in IterRecords(results_path, repair=True):  # only the indices are kept
        if not 0 <= record["index"] < len(campaign):
            raise ValueError(f"{results_path}: run index {record['index']} is not a run of "
                             f"this campaign (0..{len(campaign) - 1})")
        done.add(record["index"])
    return done


def _Wanted(campaign: Campaign, indices: Iterable[int] | None) -> Iterable[int]:
    """The runs asked for, in increasing order, checked: all (a range: nothing is listed), a
    range inside the campaign's (kept a range), or any other iterable of run indices."""
    total = len(campaign)
    if indices is None:
        return range(total)
    if isinstance(indices, range):
        if indices.step < 0:
            indices = indices[::-1]
        if len(indices) and not (0 <= indices[0] and indices[-1] < total):
            raise ValueError(f"campaign {campaign.name!r}: the runs asked for, {indices}, are "
                             f"not all runs of this campaign (0..{total - 1})")
        return indices
    try:
        wanted = sorted(set(indices))
    except TypeError:
        raise ValueError(f"campaign {campaign.name!r}: indices must be run numbers (whole "
                         f"numbers in 0..{total - 1}); got {indices!r}") from None
    bad = [i for i in wanted if isinstance(i, bool) or not isinstance(i, int)
           or not 0 <= i < total]
    if bad:
        raise ValueError(f"campaign {campaign.name!r}: indices must be run numbers (whole "
                         f"numbers in 0..{total - 1}); got {bad[:5]!r}"
                         f"{' and more' if len(bad) > 5 else ''}")
    return wanted


def _Todo(campaign: Campaign, wanted: Iterable[int], done: set) -> Iterator[RunTask]:
    """The tasks of the runs wanted and not done, made one at a time as they are asked for."""
    for index in wanted:
        if index not in done:
            yield campaign.Task(index)


def RunCampaign(campaign: Campaign, out: str | os.PathLike[str],
                executor: Executor | None = None, *,
                progress: Callable[[int, int, dict | None], object] | None = None,
                restart: bool = False, run: Callable[[RunTask], dict] = RunOne,
                indices: Iterable[int] | None = None) -> dict:
    """Runs ``campaign`` into the folder ``out`` (see the module docstring) on ``executor``
    (default :class:`~mm_drake.campaigns.executors.SequentialExecutor`).

    Args:
        progress: optional ``callback(done, total, record)`` after each run (``record`` None
            for the first call, which reports the runs already done).
        restart: delete the folder's results and start again.
        run: the function of a run (default :func:`~mm_drake.campaigns.metrics.RunOne`).
        indices: run only these runs (default: all; a ``range`` is never listed); the rest
            stay to be run.

    Returns:
        ``{"out": folder, "results": path of runs.jsonl, "ran": runs run now, "skipped": runs
        already done, "total": len(campaign), "wall_time": s}``.

    Raises:
        ValueError: ``out`` cannot hold the results (a file, not writable, another campaign's
            results), ``indices`` that are not runs of the campaign, an executor that is not
            one.
    """
    if not isinstance(campaign, Campaign):
        raise ValueError(f"RunCampaign: campaign must be a Campaign; got "
                         f"{type(campaign).__name__}")
    executor = executor or SequentialExecutor()
    if not isinstance(executor, Executor):
        raise ValueError(f"RunCampaign: executor must be an mm_drake.campaigns Executor "
                         f"(SequentialExecutor, ProcessExecutor, DaskExecutor); got "
                         f"{type(executor).__name__}")
    wanted = _Wanted(campaign, indices)
    out = OutputFolder(out, "results folder")
    done = _PrepareFolder(campaign, out, restart)
    skipped = len(done)
    total = len(campaign)
    if progress is not None:
        progress(len(done), total, None)
    start = time.perf_counter()
    ran = 0
    results_path = out / RESULTS_NAME
    tasks = _Todo(campaign, wanted, done)
    with results_path.open("a") as f:
        stream = executor.Map(run, tasks)
        try:
            for _, record in stream:
                if int(record["index"]) in done:  # a rerun of a run already recorded
                    continue
                f.write(JsonText(record) + "\n")
                f.flush()
                done.add(int(record["index"]))
                ran += 1
                if progress is not None:
                    progress(len(done), total, record)
        finally:
            stream.close()
            f.flush()
            os.fsync(f.fileno())
    return {"out": out, "results": results_path, "ran": ran, "skipped": skipped,
            "total": total, "wall_time": time.perf_counter() - start}
