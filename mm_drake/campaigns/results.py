"""A campaign's results: loading, tables against swept fields, figures, the worst runs.

    results = LoadResults("out/my_campaign")          # the folder, or its runs.jsonl
    results.SuccessRate(), results.FailureCounts()
    table = results.Table("controller_mass_scale", "natural_frequency")  # success rate heatmap
    table = results.Table("natural_frequency", value="tail_position_error", quantile=0.95)
    results.Worst("tail_position_error", 5)           # the worst records, failures first
    results.Scenario(17).Run()                       # run 17 again, alone

A column is a metric (``"final_position_error"``, ``"success"``), a varied field's path
(``"controller_mass_scale"``, ``"initial_task_error[0]"``) or an entry of a vector metric
(``"peak_tau[0]"``); missing values (a failed run's metrics) and nulls (a number that was not
finite: ``runs.jsonl`` is strict JSON) are NaN.

Axes of a table: a column with few distinct values (a grid, at most :data:`MAX_CATEGORIES`) is
tabled value by value; another is cut into ``bins`` equal bins over its range.
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.campaigns.runner import MANIFEST_NAME, RESULTS_NAME, ReadRecords
from mm_drake.files import OutputFolder, OutputPath, WriteJsonFile

if TYPE_CHECKING:
    import numpy.typing as npt
    from matplotlib.figure import Figure

    from mm_drake.scenarios.scenario import Scenario

__all__ = ["DrawHeatmap", "DrawHistogram", "LoadResults", "MAX_CATEGORIES", "Results",
           "SaveFigure", "Table", "WriteReport"]

#: A column with at most this many distinct values is a categorical axis.
MAX_CATEGORIES = 12
_ENTRY = re.compile(r"^(.*)\[(\d+)\]$")


@dataclass
class Table:
    """A statistic of a column over one or two axes. ``values`` and ``counts`` have shape
    (len(y_centers), len(x_centers)) (one row for a 1-D table); ``x_edges`` is None for a
    categorical axis (then ``x_centers`` are its values)."""

    x: str
    y: str | None
    value: str
    statistic: str
    x_centers: np.ndarray
    y_centers: np.ndarray
    x_edges: np.ndarray | None
    y_edges: np.ndarray | None
    values: np.ndarray
    counts: np.ndarray

    def AsDict(self) -> dict:
        def Plain(a):
            return [v if isinstance(v, str) or math.isfinite(v) else None for v in a.tolist()]

        return {"x": self.x, "y": self.y, "value": self.value, "statistic": self.statistic,
                "x_centers": Plain(self.x_centers), "y_centers": Plain(self.y_centers),
                "values": [[None if not math.isfinite(v) else v for v in row]
                           for row in self.values.tolist()],
                "counts": self.counts.tolist()}


class Results:
    """The records of a campaign, by run index (see the module docstring)."""

    def __init__(self, records: Iterable[dict], manifest: dict | None = None) -> None:
        by_index = {}
        for record in records:
            by_index[int(record["index"])] = record  # a later line of a run replaces it
        self.records = [by_index[i] for i in sorted(by_index)]
        self.manifest = manifest or {}

    def __len__(self) -> int:
        return len(self.records)

    def __repr__(self):
        total = self.manifest.get("runs")
        of = f" of {total}" if total is not None else ""
        return (f"Results({len(self)}{of} runs, {len(self.Ok())} ok, "
                f"{len(self) - len(self.Ok())} failed, success rate {self.SuccessRate():.3f})")

    @property
    def campaign_name(self) -> str:
        return self.manifest.get("campaign", {}).get("name", "campaign")

    def Ok(self) -> list:
        return [r for r in self.records if r.get("status") == "ok"]

    def Failed(self) -> list:
        return [r for r in self.records if r.get("status") != "ok"]

    def Record(self, index: int) -> dict:
        for record in self.records:
            if int(record["index"]) == index:
                return record
        raise KeyError(f"no run {index} in the results")

    def SuccessRate(self) -> float:
        """Successful runs / runs (NaN without runs)."""
        if not self.records:
            return math.nan
        return sum(bool(r.get("success")) for r in self.records) / len(self.records)

    def FailureCounts(self) -> dict:
        """Failed runs by kind (``invalid``, ``divergence``, ``budget``, ``exception``,
        ``worker_lost``) and successful runs' failed criteria (``tracking``, ...)."""
        counts = {}
        for r in self.records:
            if r.get("failure"):
                key = r["failure"]["kind"]
                counts[key] = counts.get(key, 0) + 1
            for name in r.get("failed_criteria", []):
                counts[f"criterion:{name}"] = counts.get(f"criterion:{name}", 0) + 1
        return counts

    def Columns(self) -> list:
        """The names :meth:`Column` takes: metrics and varied fields."""
        names = set()
        for r in self.records:
            names.update(k for k, v in r.items() if k not in (
                "parameters", "scenario", "timing", "failure", "failed_criteria",
                "coordinates") and not isinstance(v, dict))
            names.update(r.get("parameters", {}))
        return sorted(names)

    def Column(self, name: str) -> np.ndarray:
        """The values of a column, one per run (see the module docstring): floats, NaN where
        missing or not a number; booleans as 0/1."""
        out = []
        for v in self.Values(name):
            out.append(float(v) if isinstance(v, (bool, int, float)) else math.nan)
        return np.array(out, dtype=float)

    def Values(self, name: str) -> list:
        """The values of a column as recorded, one per run (None where missing)."""
        match = _ENTRY.match(name)
        values = []
        found = not self.records
        for r in self.records:
            parameters = r.get("parameters", {})
            entry = None
            if name in parameters:
                value = parameters[name]
            elif name in r:
                value = r[name]
            elif match and match.group(1) in r:
                value, entry = r[match.group(1)], int(match.group(2))
            elif match and match.group(1) in parameters:
                value, entry = parameters[match.group(1)], int(match.group(2))
            elif name == "wall_time" and "wall_time" in r.get("timing", {}):
                value = r["timing"]["wall_time"]
            else:
                values.append(None)
                continue
            found = True
            if entry is not None:
                value = value[entry] if isinstance(value, list) and entry < len(value) else None
            values.append(value)
        if not found:
            raise KeyError(f"no column {name!r}; the columns are {self.Columns()}")
        return values

    def _Axis(self, name, bins):
        raw = self.Values(name)
        if any(isinstance(v, str) for v in raw):  # categories by name (e.g. null_space)
            distinct = sorted({v for v in raw if isinstance(v, str)})
            index = np.array([distinct.index(v) if isinstance(v, str) else -1 for v in raw])
            return np.array(distinct, dtype=object), None, index
        column = self.Column(name)
        finite = column[np.isfinite(column)]
        distinct = np.unique(finite)
        if distinct.size == 0:
            raise ValueError(f"column {name!r} has no values to table")
        if distinct.size <= MAX_CATEGORIES and bins is None:
            index = np.full(column.shape, -1)
            for k, value in enumerate(distinct):
                index[column == value] = k
            return distinct, None, index
        bins = 8 if bins is None else int(bins)
        edges = np.linspace(distinct[0], distinct[-1], bins + 1)
        index = np.clip(np.searchsorted(edges, column, side="right") - 1, 0, bins - 1)
        index[~np.isfinite(column)] = -1
        return 0.5 * (edges[:-1] + edges[1:]), edges, index

    def Table(self, x: str, y: str | None = None, value: str | npt.ArrayLike = "success",
              quantile: float | None = None, bins: int | None = None,
              name: str | None = None) -> Table:
        """``value``'s mean (``quantile`` None; for ``"success"``, the success rate, failures
        counting as 0) or quantile (failed runs left out) per cell of ``x`` (and ``y``).
        ``value`` is a column's name or an array of one value per run (NaN: none), then
        called ``name``."""
        if bins is not None and (isinstance(bins, bool) or not isinstance(bins, int)
                                 or bins < 1):
            raise ValueError(f"Table: bins must be a whole number >= 1 (or None: a grid's "
                             f"values, else 8 bins); got {bins!r}")
        if quantile is not None and (isinstance(quantile, bool) or not isinstance(
                quantile, (int, float)) or not 0.0 <= quantile <= 1.0):
            raise ValueError(f"Table: quantile must be a number in [0, 1] (or None: the "
                             f"mean); got {quantile!r}")
        x_centers, x_edges, ix = self._Axis(x, bins)
        if y is not None:
            y_centers, y_edges, iy = self._Axis(y, bins)
        else:
            y_centers, y_edges, iy = np.array([0.0]), None, np.zeros(len(self.records), int)
        if isinstance(value, str):
            column = self.Column(value)
            if value == "success":
                column = np.nan_to_num(column, nan=0.0)
        else:
            column = np.asarray(value, dtype=float)
            if column.shape != (len(self.records),):
                raise ValueError(f"a table's values must be one per run ({len(self.records)}); "
                                 f"got shape {column.shape}")
            value = name or "value"
        values = np.full((len(y_centers), len(x_centers)), np.nan)
        counts = np.zeros(values.shape, dtype=int)
        for j in range(len(y_centers)):
            for i in range(len(x_centers)):
                cell = column[(ix == i) & (iy == j)]
                counts[j, i] = cell.size
                cell = cell[np.isfinite(cell)]
                if cell.size:
                    values[j, i] = (np.mean(cell) if quantile is None else
                                    np.quantile(cell, quantile))
        statistic = "mean" if quantile is None else f"quantile {quantile:g}"
        return Table(x=x, y=y, value=value, statistic=statistic, x_centers=x_centers,
                     y_centers=y_centers, x_edges=x_edges, y_edges=y_edges, values=values,
                     counts=counts)

    def Quantiles(self, name: str,
                  quantiles: Sequence[float] = (0.0, 0.5, 0.9, 0.95, 0.99, 1.0)) -> dict:
        """Quantiles of a column over the runs that have it."""
        column = self.Column(name)
        column = column[np.isfinite(column)]
        if column.size == 0:
            return {}
        return {f"q{q:g}": float(np.quantile(column, q)) for q in quantiles}

    def Worst(self, metric: str = "tail_position_error", count: int = 10) -> list:
        """The ``count`` worst records: failed runs first (by index), then the runs with the
        largest ``metric``."""
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            raise ValueError(f"Worst: count must be a whole number >= 0; got {count!r}")
        failed = self.Failed()
        ok = sorted(self.Ok(), key=lambda r: -(_Number(r.get(metric))))
        return (failed + ok)[:count]

    def Scenario(self, index: int) -> Scenario:
        """Run ``index``'s scenario (from its record), to run it again alone."""
        from mm_drake.scenarios.scenario import Scenario

        record = self.Record(index)
        if record.get("scenario") is None:
            raise ValueError(f"run {index} has no scenario: {record['failure']['message']}")
        try:
            return Scenario(**record["scenario"])
        except TypeError as err:  # fields of another version of mm_drake
            raise ValueError(f"run {index}'s recorded scenario is not a Scenario of this "
                             f"version of mm_drake: {err}") from None


def _Number(value) -> float:
    return float(value) if isinstance(value, (int, float)) and not isinstance(value, bool) else (
        -math.inf)


def LoadResults(path: str | os.PathLike[str]) -> Results:
    """The results in a campaign's folder, or in a ``runs.jsonl`` file (one line)."""
    path = Path(path)
    folder = path if path.is_dir() else path.parent
    results_path = path / RESULTS_NAME if path.is_dir() else path
    if not results_path.exists():
        raise ValueError(f"no results at {path} (expected {RESULTS_NAME} there)")
    manifest = None
    manifest_path = folder / MANIFEST_NAME
    if manifest_path.exists():
        try:
            manifest = json.loads(manifest_path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as err:
            raise ValueError(f"{manifest_path}: not a campaign manifest (not JSON: {err})") \
                from None
        if not isinstance(manifest, dict):
            raise ValueError(f"{manifest_path}: not a campaign manifest (a JSON object); got "
                             f"{type(manifest).__name__}")
    return Results(ReadRecords(results_path), manifest)


# ---- figures ---------------------------------------------------------------------------------

def _NewFigure(cols, figsize):
    """A figure of one row of ``cols`` axes (matplotlib is imported only when one is drawn)."""
    from mm_drake.analysis.plots import NewFigure

    fig, axes = NewFigure(1, cols, figsize, squeeze=False)
    return fig, axes[0]


def _Ticks(centers):
    return [v if isinstance(v, str) else f"{v:.3g}" for v in centers]


def DrawHeatmap(tables: Table | Iterable[Table], titles: Sequence[str] | None = None,
                label: str | None = None, vmin: float | None = None, vmax: float | None = None,
                cmap: str = "viridis", annotate: bool = True,
                figsize: tuple[float, float] | None = None) -> Figure:
    """One heatmap per table (side by side, one color scale), each cell annotated with its
    value; returns the matplotlib Figure (no pyplot)."""
    tables = [tables] if isinstance(tables, Table) else list(tables)
    fig, axes = _NewFigure(len(tables), figsize or (4.6 * len(tables) + 1.0, 4.0))
    finite = np.concatenate([t.values[np.isfinite(t.values)] for t in tables])
    vmin = vmin if vmin is not None else (float(finite.min()) if finite.size else 0.0)
    vmax = vmax if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    image = None
    for k, (ax, table) in enumerate(zip(axes, tables)):
        image = ax.imshow(table.values, origin="lower", aspect="auto", cmap=cmap, vmin=vmin,
                          vmax=vmax, interpolation="nearest")
        ax.set_xticks(range(len(table.x_centers)), _Ticks(table.x_centers))
        ax.set_xlabel(table.x)
        if table.y is not None:
            ax.set_yticks(range(len(table.y_centers)), _Ticks(table.y_centers))
            ax.set_ylabel(table.y)
        else:
            ax.set_yticks([])
        if annotate:
            middle = 0.5 * (vmin + vmax)
            for j in range(table.values.shape[0]):
                for i in range(table.values.shape[1]):
                    v = table.values[j, i]
                    text = "–" if not math.isfinite(v) else f"{v:.2g}"
                    ax.text(i, j, text, ha="center", va="center", fontsize="x-small",
                            color="white" if (math.isfinite(v) and v < middle) else "black")
        title = titles[k] if titles else f"{table.value} ({table.statistic})"
        ax.set_title(title, fontsize="medium")
    fig.colorbar(image, ax=list(axes), label=label or tables[0].value, shrink=0.9)
    return fig


def DrawHistogram(results: Results, name: str, bins: int = 30, log_x: bool = False,
                  label: str | None = None,
                  figsize: tuple[float, float] = (5.5, 3.6)) -> Figure:
    """The histogram of a column over the runs that have it; returns the Figure."""
    column = results.Column(name)
    column = column[np.isfinite(column)]
    fig, (ax,) = _NewFigure(1, figsize)
    if column.size:
        if log_x:
            positive = column[column > 0.0]
            low = positive.min() if positive.size else 1e-12
            edges = np.logspace(np.log10(low), np.log10(max(column.max(), low * 10)), bins + 1)
            ax.hist(np.maximum(column, low), bins=edges)
            ax.set_xscale("log")
        else:
            ax.hist(column, bins=bins)
    ax.set_xlabel(label or name)
    ax.set_ylabel("runs")
    ax.set_title(f"{name}: {column.size} runs", fontsize="medium")
    return fig


def SaveFigure(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Writes a figure (PNG or SVG by the ending, 120 dpi, the same bytes for the same figure);
    returns the path."""
    from mm_drake.analysis.plots import SaveFigureDeterministically

    path = OutputPath(path, "figure")
    SaveFigureDeterministically(fig, path, dpi=120)
    return path


#: Metrics summarized by :func:`WriteReport` when the runs have them.
REPORT_METRICS = ("final_position_error", "final_angle_error", "tail_position_error",
                  "tail_angle_error", "peak_position_error", "settling_time",
                  "min_manipulability", "joint_limit_margin", "max_constraint_violation",
                  "derivative_evaluations", "wall_time")


def WriteReport(results: Results, out: str | os.PathLike[str], x: str | None = None,
                y: str | None = None,
                worst_metric: str = "tail_position_error", worst_count: int = 5) -> dict:
    """Writes ``report.json`` (success rate, failures by kind, quantiles of the metrics, the
    worst runs), the figures (``success.png`` against ``x`` and ``y``: by default the
    campaign's first two grid fields; histograms of the errors and margins) and the worst runs'
    scenarios (``worst/run_<index>.yaml``, each rerun alone by ``mm-drake simulate --scenario
    FILE``) into ``out``; returns the report."""
    out = OutputFolder(out, "report folder")
    files = []
    vary = results.manifest.get("campaign", {}).get("vary", {})
    grids = [path for path, d in vary.items() if "grid" in d]
    if x is None and grids:
        x = grids[0]
        y = grids[1] if len(grids) > 1 and y is None else y
    report = {"campaign": results.campaign_name, "runs": len(results),
              "planned_runs": results.manifest.get("runs"),
              "success_rate": results.SuccessRate(), "ok": len(results.Ok()),
              "failed": len(results.Failed()), "failures": results.FailureCounts(),
              "metrics": {}, "tables": {}, "worst": []}
    columns = set(results.Columns())
    for name in REPORT_METRICS:
        if name in columns or name == "wall_time":
            try:
                quantiles = results.Quantiles(name)
            except KeyError:  # no run has a wall time (e.g. every worker was lost)
                continue
            if quantiles:
                report["metrics"][name] = quantiles
    if x is not None and results.records:
        table = results.Table(x, y)
        report["tables"]["success"] = table.AsDict()
        files.append(SaveFigure(DrawHeatmap(table, titles=["success rate"], vmin=0.0,
                                             vmax=1.0, label="success rate"),
                                 out / "success.png"))
        if worst_metric in columns:
            table = results.Table(x, y, value=worst_metric, quantile=0.95)
            report["tables"][f"{worst_metric}_q95"] = table.AsDict()
            files.append(SaveFigure(DrawHeatmap(table, cmap="magma"),
                                     out / f"{worst_metric}_q95.png"))
    for name, log_x in (("tail_position_error", True), ("final_position_error", True),
                        ("min_manipulability", False), ("joint_limit_margin", False)):
        if name in columns and np.isfinite(results.Column(name)).any():
            files.append(SaveFigure(DrawHistogram(results, name, log_x=log_x),
                                     out / f"hist_{name}.png"))
    worst_folder = out / "worst"
    for record in results.Worst(worst_metric, worst_count):
        entry = {"index": record["index"], "status": record.get("status"),
                 worst_metric: record.get(worst_metric), "parameters": record.get("parameters"),
                 "failure": {k: v for k, v in record["failure"].items() if k != "traceback"}
                 if record.get("failure") else None}
        if record.get("scenario") is not None:
            path = worst_folder / f"run_{int(record['index']):05d}.yaml"
            results.Scenario(int(record["index"])).Save(path, header=(
                f"run {record['index']} of campaign {results.campaign_name!r}: "
                f"{worst_metric} = {record.get(worst_metric)!r}, status "
                f"{record.get('status')}\nrerun alone: mm-drake simulate --scenario {path}"))
            entry["scenario_file"] = str(path)
            files.append(path)
        report["worst"].append(entry)
    report_path = out / "report.json"
    report["files"] = [str(f) for f in files] + [str(report_path)]
    WriteJsonFile(report_path, report, "campaign report", indent=1)
    return report
