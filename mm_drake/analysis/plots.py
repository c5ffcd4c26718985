"""Figures of a closed-loop simulation (matplotlib, Agg backend: no display needed).

:func:`WritePaperFigures` writes, as PNG and SVG each:

- ``posture_error``: the task error, the paper's Figure 2 (r̃: position errors in m, yaw error
  in rad; for a 6-D pose on SO(3) a position panel in m and an orientation panel in rad);
- ``path``: the end effector's path against the desired one in the floor plane, with the base's;
- ``actuators``: actuator velocities η(t) and forces τ(t);
- ``constraint_and_manipulability``: the constraint force λ(t) and the manipulability w(t).

and :func:`PlotJointLimits` writes ``joint_limits``: every joint with limits as its position
within its range (for TIAGo's scenario).

Every axis is labelled with its unit (SI). The figures are drawn on matplotlib's Agg canvas
directly (``matplotlib.figure.Figure`` + ``FigureCanvasAgg``), without pyplot: nothing here
changes the process's matplotlib backend (a notebook importing this module keeps its own).
Each ``PlotX`` writes the Figure that ``DrawX`` returns. Units and labels come from the result
(``result.units``, derived from the model, and ``result.names``), so they are right for any
robot; every legend sits outside its axes, where it hides no data. Saved files are the same
bytes for the same figure (:func:`SaveFigureDeterministically`).
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import matplotlib
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

if TYPE_CHECKING:
    import numpy.typing as npt
    from matplotlib.axes import Axes
    from matplotlib.legend import Legend

    from mm_drake.systems.closed_loop import SimulationResult

__all__ = [
    "CoordinateLabel",
    "DrawActuators",
    "DrawConstraintAndManipulability",
    "DrawJointLimits",
    "DrawPath",
    "DrawPostureError",
    "FIGURE_FORMATS",
    "FIGURE_STEMS",
    "LegendOutside",
    "NewFigure",
    "PlotActuators",
    "PlotConstraintAndManipulability",
    "PlotJointLimits",
    "PlotPath",
    "PlotPostureError",
    "SaveFigureDeterministically",
    "SaveFigures",
    "WritePaperFigures",
]

#: Formats written for every figure.
FIGURE_FORMATS = ("png", "svg")
#: The file stems :func:`WritePaperFigures` writes (one file per stem and format).
FIGURE_STEMS = ("posture_error", "path", "actuators", "constraint_and_manipulability")

_GREEK = {"alpha": "α", "beta": "β", "gamma": "γ", "delta": "δ", "epsilon": "ε", "theta": "θ",
          "phi": "φ", "psi": "ψ", "omega": "ω", "eta": "η", "lambda": "λ", "mu": "μ"}
_GREEK_WORD = re.compile(r"(?<![A-Za-z])(" + "|".join(sorted(_GREEK, key=len, reverse=True))
                         + r")(?![a-z])")
_DOT = "\u0307"  # combining dot above: θ̇


def _Greek(name: str) -> str:
    """Greek letters for their names in a coordinate name: ``phi_E`` -> ``φ_E``,
    ``theta4`` -> ``θ4``; other names unchanged (``x_E``, ``vx_B``)."""
    return _GREEK_WORD.sub(lambda m: _GREEK[m.group(1)], name)


def _Label(name: str) -> str:
    """A readable label of a coordinate or velocity name: ``theta4dot`` -> ``θ̇4``,
    ``phidot`` -> ``φ̇``, ``j1dot`` -> ``j̇1``, ``phi_E`` -> ``φ_E``, ``v`` -> ``v``."""
    if name.endswith("dot") and len(name) > 3:
        base = _Greek(name[:-3])
        match = re.match(r"(\D+?)(\d.*)?$", base)
        letters, rest = match.group(1), match.group(2) or ""
        return f"{letters}{_DOT}{rest}"
    return _Greek(name)


def CoordinateLabel(name: str) -> str:
    """The label the figures give a coordinate or velocity name (``theta4dot`` -> ``θ̇4``),
    for other modules' figures."""
    return _Label(name)


def _TauLabel(eta_name: str) -> str:
    """τ's label from the actuator velocity it does work on: ``v`` -> ``τ_v``,
    ``phidot`` -> ``τ_φ``, ``theta4dot`` -> ``τ_θ4``."""
    base = eta_name[:-3] if eta_name.endswith("dot") and len(eta_name) > 3 else eta_name
    return f"τ_{_Greek(base)}"


def _Names(result, key, count):
    names = list(result.names.get(key) or [])
    return names if len(names) == count else [str(i) for i in range(count)]


def _Units(result, key, count):
    units = result.units.get(key) if getattr(result, "units", None) else None
    units = list(units) if units is not None and not isinstance(units, str) else []
    return units if len(units) == count else ["?"] * count


#: What the saved files would otherwise carry that changes from run to run or from one
#: matplotlib version to the next: the SVG's creation date, the PNG's software version.
_VOLATILE_METADATA = {"svg": {"Date": None}, "png": {"Software": None}}
#: A fixed salt for the ids of an SVG's clip paths and glyphs (matplotlib draws a random one
#: per process when ``svg.hashsalt`` is None).
SVG_HASH_SALT = "mm_drake"


def SaveFigureDeterministically(fig: Figure, path: str | os.PathLike[str],
                                **savefig_kwargs) -> Path:
    """``fig.savefig(path, ...)`` so that the same figure gives the same bytes in every run:
    no date in an SVG and fixed SVG ids (``svg.hashsalt`` set only for this call, in an
    ``rc_context``), no software version in a PNG. The format is the path's suffix."""
    path = Path(path)
    fmt = savefig_kwargs.pop("format", None) or path.suffix.lower().lstrip(".")
    metadata = {**_VOLATILE_METADATA.get(fmt, {}), **savefig_kwargs.pop("metadata", {})}
    with matplotlib.rc_context({"svg.hashsalt": SVG_HASH_SALT}):
        fig.savefig(path, format=fmt, metadata=metadata or None, **savefig_kwargs)
    return path


def NewFigure(rows: int, cols: int, figsize: tuple[float, float],
              **subplots_kwargs: Any) -> tuple[Figure, Any]:
    """A Figure on an Agg canvas (constrained layout) and its axes
    (``Figure.subplots(rows, cols, **subplots_kwargs)``), no pyplot involved."""
    # Constrained layout makes room for the legends outside the axes.
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(rows, cols, **subplots_kwargs)


def LegendOutside(ax: Axes, **legend_kwargs: Any) -> Legend:
    """The legend to the right of the axes, where it hides no data (the saved figure's tight
    bounding box takes it in)."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                     fontsize="small", **legend_kwargs)


def SaveFigures(fig: Figure, out_dir: str | os.PathLike[str], stem: str,
                formats: Iterable[str] = FIGURE_FORMATS) -> list[Path]:
    """Writes ``fig`` as ``<out_dir>/<stem>.<format>`` for each format (``out_dir`` created;
    PNG at 150 dpi; tight bounding box; :func:`SaveFigureDeterministically`); returns the
    paths."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in formats:
        path = out_dir / f"{stem}.{fmt}"
        SaveFigureDeterministically(fig, path, dpi=150 if fmt == "png" else None,
                                    bbox_inches="tight")
        paths.append(path)
    return paths


def _GroupByUnit(units):
    """{unit: [indices]} in order of first appearance."""
    groups = {}
    for i, unit in enumerate(units):
        groups.setdefault(unit, []).append(i)
    return groups


def _HasRotationRows(result: SimulationResult) -> bool:
    """True for a result of a task whose error has rotation rows (``"pose_so3"``)."""
    from mm_drake.kinematics.tasks import TASK_POSTURES

    task = TASK_POSTURES.get(result.names.get("task")) if getattr(result, "names", None) else None
    return bool(task is not None and task.rotation_rows)


def DrawPostureError(result: SimulationResult) -> Figure:
    """Figure 2: the task error, one panel per unit (positions [m] above, angles [rad] below):
    r̃(t) = r_d − r (angles wrapped); for a 6-D pose on SO(3) (``"pose_so3"``) the position
    error p_d − p_WE and the orientation error Log(R_d R_WEᵀ), a rotation vector in W."""
    count = result.posture_error.shape[1]
    names = _Names(result, "posture_error", count)
    groups = _GroupByUnit(_Units(result, "posture_error", count))
    so3 = _HasRotationRows(result)
    rows = len(groups)
    fig, axes = NewFigure(rows, 1, (7.6, 2.6 * rows + 0.6), sharex=True, squeeze=False)
    t = result.times
    for ax, (unit, indices) in zip(axes[:, 0], groups.items()):
        for i in indices:
            ax.plot(t, result.posture_error[:, i],
                    label=f"{'e' if so3 else 'r̃'} {_Label(names[i])}")
        ax.axhline(0.0, color="0.6", linewidth=0.8)
        what = ("position" if unit == "m" else "orientation") if so3 else "posture"
        ax.set_ylabel(f"{what} error [{unit}]")
        ax.grid(True, alpha=0.3)
        LegendOutside(ax)
    axes[-1, 0].set_xlabel("time t [s]")
    axes[0, 0].set_title(
        "Task error e(t) = (p_d − p_E, Log(R_d R_WEᵀ)) (as Figure 2)" if so3
        else "Task-space posture error r̃(t) = r_d(t) − r(t) (Figure 2)")
    return fig


def PlotPostureError(result: SimulationResult, out_dir: str | os.PathLike[str],
                     stem: str = "posture_error", formats: Iterable[str] = FIGURE_FORMATS) -> list:
    """:func:`DrawPostureError` written to ``out_dir/<stem>.<format>``; returns the paths."""
    return SaveFigures(DrawPostureError(result), out_dir, stem, formats)


def DrawPath(result: SimulationResult) -> Figure:
    """The end effector's path (x_E, y_E) against the desired path, with the base's (x, y)."""
    fig, ax = NewFigure(1, 1, (7.6, 6.0))
    ax.plot(result.r_d[:, 0], result.r_d[:, 1], "--", color="0.4", label="desired r_d")
    ax.plot(result.r[:, 0], result.r[:, 1], color="C0", label="end effector r")
    ax.plot(result.q[:, 0], result.q[:, 1], color="C3", label="base (x, y)")
    ax.plot(result.r[0, 0], result.r[0, 1], "o", color="C0", label="start (end effector)")
    ax.plot(result.q[0, 0], result.q[0, 1], "o", color="C3", label="start (base)")
    ax.plot(result.r_d[0, 0], result.r_d[0, 1], "x", color="0.2", label="start (desired)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(True, alpha=0.3)
    LegendOutside(ax)
    ax.set_title("Paths in the floor plane")
    return fig


def PlotPath(result: SimulationResult, out_dir: str | os.PathLike[str], stem: str = "path",
             formats: Iterable[str] = FIGURE_FORMATS) -> list:
    """:func:`DrawPath` written to ``out_dir/<stem>.<format>``; returns the paths."""
    return SaveFigures(DrawPath(result), out_dir, stem, formats)


def DrawActuators(result: SimulationResult) -> Figure:
    """η(t) (above) and τ(t) (below), one panel per unit (m/s | rad/s above, N | N m below:
    a linear speed's τ is a force, an angular rate's a torque; units from ``result.units``)."""
    m = result.eta.shape[1]
    names = _Names(result, "eta", m)
    eta_groups = _GroupByUnit(_Units(result, "eta", m))
    tau_groups = _GroupByUnit(_Units(result, "tau", m))
    cols = max(len(eta_groups), len(tau_groups))
    fig, axes = NewFigure(2, cols, (6.2 * cols, 6.0), sharex=True, squeeze=False)
    t = result.times
    rows = ((result.eta, eta_groups, lambda u: f"actuator velocity η [{u}]", _Label),
            (result.tau, tau_groups,
             lambda u: f"{'force' if u == 'N' else 'torque' if u == 'N m' else 'τ'} [{u}]",
             _TauLabel))
    for row, (data, groups, ylabel, label) in enumerate(rows):
        for col, (unit, indices) in enumerate(groups.items()):
            ax = axes[row][col]
            for i in indices:
                ax.plot(t, data[:, i], label=label(names[i]))
            ax.set_ylabel(ylabel(unit))
            ax.grid(True, alpha=0.3)
            LegendOutside(ax)
        for col in range(len(groups), cols):
            axes[row][col].axis("off")
    for col in range(cols):
        axes[1][col].set_xlabel("time t [s]")
    fig.suptitle("Actuator velocities η(t) and the forces and torques τ(t) that drive them")
    return fig


def PlotActuators(result: SimulationResult, out_dir: str | os.PathLike[str],
                  stem: str = "actuators", formats: Iterable[str] = FIGURE_FORMATS) -> list:
    """:func:`DrawActuators` written to ``out_dir/<stem>.<format>``; returns the paths."""
    return SaveFigures(DrawActuators(result), out_dir, stem, formats)


def DrawConstraintAndManipulability(result: SimulationResult,
                                    damping_threshold: float | None = None) -> Figure:
    """λ(t) (the wheels' constraint forces, units from ``result.units``: for the paper's
    robot the floor's lateral force on the wheels, N) and w(t) = √det(B Bᵀ) (for the paper's
    planar-pose task w = √2 a4 |cos θ4|, a length in m)."""
    fig, (ax1, ax2) = NewFigure(2, 1, (7.6, 5.6), sharex=True)
    t = result.times
    k = result.lambda_.shape[1]
    units = _Units(result, "lambda", k)
    names = _Names(result, "lambda", k)
    for i in range(k):
        ax1.plot(t, result.lambda_[:, i], label=f"λ {names[i]} [{units[i]}]" if k > 1
                 else "λ (lateral, toward the base's right)")
    ax1.axhline(0.0, color="0.6", linewidth=0.8)
    lam_unit = units[0] if len(set(units)) == 1 else "N, N m"
    ax1.set_ylabel(f"constraint force λ [{lam_unit}]" if k else "no constraint (k = 0)")
    ax1.grid(True, alpha=0.3)
    if k:
        LegendOutside(ax1)
    ax2.plot(t, result.manipulability, color="C2", label="w = √det(B Bᵀ)")
    if damping_threshold:
        ax2.axhline(damping_threshold, color="C3", linestyle=":",
                    label=f"damping threshold w₀ = {damping_threshold:g}")
    ax2.set_ylim(bottom=0.0)
    w_unit = result.units.get("manipulability", "?") if getattr(result, "units", None) else "?"
    ax2.set_ylabel(f"manipulability w [{w_unit}]" if w_unit != "mixed"
                   else "manipulability w (mixed units)")
    ax2.set_xlabel("time t [s]")
    ax2.grid(True, alpha=0.3)
    LegendOutside(ax2)
    fig.suptitle("Constraint force and manipulability")
    return fig


def PlotConstraintAndManipulability(result: SimulationResult, out_dir: str | os.PathLike[str],
                                    stem: str = "constraint_and_manipulability",
                                    formats: Iterable[str] = FIGURE_FORMATS,
                                    damping_threshold: float | None = None) -> list:
    """:func:`DrawConstraintAndManipulability` written to ``out_dir/<stem>.<format>``; returns
    the paths."""
    return SaveFigures(DrawConstraintAndManipulability(result, damping_threshold=damping_threshold),
                 out_dir, stem, formats)


def DrawJointLimits(result: SimulationResult,
                    position_limits: tuple[npt.ArrayLike, npt.ArrayLike],
                    margin: float | None = None) -> Figure:
    """Every coordinate of q that has two finite limits, as its position within its range,
    ``(q − lower)/(upper − lower)`` (0 at the lower limit, 1 at the upper), against time; with
    ``margin`` (the ``"joint_limits"`` null space's β) the bands next to the limits shaded."""
    import numpy as np

    lower, upper = (np.asarray(v, dtype=float) for v in position_limits)
    limited = [i for i in range(len(lower)) if np.isfinite(lower[i]) and np.isfinite(upper[i])
               and upper[i] > lower[i]]
    names = _Names(result, "q", result.q.shape[1])
    fig, ax = NewFigure(1, 1, (7.6, 4.2))
    t = result.times
    for i in limited:
        ax.plot(t, (result.q[:, i] - lower[i]) / (upper[i] - lower[i]), label=_Label(names[i]))
    for bound in (0.0, 1.0):
        ax.axhline(bound, color="C3", linewidth=1.0)
    if margin:
        ax.axhspan(0.0, margin, color="C3", alpha=0.08, label=f"limit bands (β = {margin:g})")
        ax.axhspan(1.0 - margin, 1.0, color="C3", alpha=0.08)
    ax.set_ylim(-0.05, 1.05)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("position within the joint's range [-]")
    ax.grid(True, alpha=0.3)
    if limited:
        LegendOutside(ax)
    ax.set_title("Joints within their limits (0: lower limit, 1: upper limit)")
    return fig


def PlotJointLimits(result: SimulationResult,
                    position_limits: tuple[npt.ArrayLike, npt.ArrayLike],
                    out_dir: str | os.PathLike[str], stem: str = "joint_limits",
                    formats: Iterable[str] = FIGURE_FORMATS,
                    margin: float | None = None) -> list:
    """:func:`DrawJointLimits` written to ``out_dir/<stem>.<format>``; returns the paths."""
    return SaveFigures(DrawJointLimits(result, position_limits, margin=margin), out_dir, stem,
                 formats)


def WritePaperFigures(result: SimulationResult, out_dir: str | os.PathLike[str],
                      formats: Iterable[str] = FIGURE_FORMATS,
                      damping_threshold: float | None = None) -> list:
    """All four figures of ``result`` into ``out_dir``; returns the written paths."""
    paths = []
    paths += PlotPostureError(result, out_dir, formats=formats)
    paths += PlotPath(result, out_dir, formats=formats)
    paths += PlotActuators(result, out_dir, formats=formats)
    paths += PlotConstraintAndManipulability(result, out_dir, formats=formats,
                                             damping_threshold=damping_threshold)
    return paths
