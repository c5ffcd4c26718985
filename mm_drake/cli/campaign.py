"""``mm-drake campaign``: a Monte Carlo campaign file (``mm_drake.campaigns``) on one core,
local worker processes or a Dask cluster, with a progress bar; resumable; its report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from mm_drake.cli.arguments import CommandError, PositiveCount
from mm_drake.cli.outputs import PrepareFolder
from mm_drake.cli.report import Count


def CampaignCommand(args: argparse.Namespace) -> int:
    from mm_drake.campaigns import LoadCampaign, LoadResults, MakeExecutor, RunCampaign
    from mm_drake.campaigns.results import WriteReport

    campaign = LoadCampaign(args.config)
    out = PrepareFolder(args.out or str(Path("out") / campaign.name), "--out")
    if args.scheduler is not None and args.scheduler != "local" and args.workers is not None:
        raise CommandError("--workers sizes a local cluster; the workers of the cluster at "
                           f"{args.scheduler!r} are started on its machines ('dask worker "
                           "ADDRESS')")
    indices = None if args.runs is None else range(min(args.runs, len(campaign)))
    executor = MakeExecutor(workers=args.workers, scheduler=args.scheduler)
    print(f"campaign {campaign.name!r}: {len(campaign)} runs, seed {campaign.seed}, on "
          f"{executor.description}; results in {out}/")
    bar = None
    failures = [0]

    def Progress(done, total, record):
        nonlocal bar
        if record is None:
            if done:
                print(f"resuming: {done} of {total} runs already done")
            if not args.no_progress:
                from tqdm import tqdm

                bar = tqdm(total=total, initial=done, unit="run", desc="runs",
                           dynamic_ncols=True)
            return
        if record.get("status") != "ok":
            failures[0] += 1
        if bar is not None:
            bar.update(1)
            bar.set_postfix(failed=failures[0], refresh=False)

    try:
        with executor:
            info = RunCampaign(campaign, out, executor, progress=Progress,
                               restart=args.restart, indices=indices)
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        done = len(LoadResults(out))
        print(f"mm-drake campaign: interrupted: {done} of {len(campaign)} runs are in "
              f"{out}/runs.jsonl; run the same command again to resume", file=sys.stderr)
        return 130
    finally:
        if bar is not None:
            bar.close()
    results = LoadResults(out)
    report = WriteReport(results, out)
    rate = 60.0 * info["ran"] / info["wall_time"] if info["wall_time"] > 0 else float("nan")
    print(f"ran {Count(info['ran'], 'run')} in {info['wall_time']:.1f} s ({rate:.1f} "
          f"runs/min); {len(results)} of {len(campaign)} runs done")
    succeeded = sum(bool(r.get("success")) for r in results.records)
    kinds = ", ".join(f"{k} {v}" for k, v in sorted(report["failures"].items()))
    print(f"success rate {report['success_rate']:.3f}: {succeeded} of {len(results)} runs met "
          f"the criteria; {report['ok']} ran to the end, {report['failed']} did not"
          f"{' (' + kinds + ')' if kinds else ''}")
    for entry in report["worst"][:3]:
        if entry.get("scenario_file"):
            print(f"  worst: run {entry['index']} ({entry['status']}): mm-drake simulate "
                  f"--scenario {entry['scenario_file']}")
    print(f"wrote {out}/runs.jsonl, {out}/report.json and "
          f"{Count(len(report['files']) - 1, 'more file')}")
    return 0


def AddCampaignParser(sub: argparse._SubParsersAction) -> None:
    """The ``campaign`` command's parser, added to ``sub``."""
    p = sub.add_parser("campaign", help="run a Monte Carlo campaign file (resumable) and "
                                        "write its results, report and figures")
    p.add_argument("config", metavar="CONFIG", help="the campaign file (.toml, .yaml)")
    p.add_argument("--workers", type=PositiveCount, default=None,
                   help="run on N local worker processes (default: <sequential>, in this "
                        "process); with --scheduler local, the LocalCluster's size")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run on a Dask cluster: 'local' for a LocalCluster on this machine, or "
                        "a scheduler's address, e.g. tcp://host:8786 (start it with 'dask "
                        "scheduler', workers with 'dask worker ADDRESS')")
    p.add_argument("--out", default=None,
                   help="the results folder (default: <out/NAME>, NAME the campaign's); "
                        "running again on it resumes the campaign")
    p.add_argument("--restart", action="store_true",
                   help="delete the folder's results and start the campaign again")
    p.add_argument("--runs", type=PositiveCount, default=None,
                   help="run only the first N runs (default: <all>); the rest stay to be run")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
