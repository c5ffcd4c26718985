"""A live teleoperation session: the closed loop of a scenario runs at real time while the user
moves the end effector's target on a Meshcat page (:mod:`mm_drake.teleop.page`).

What runs. The scenario's robot, start, gains and controller (the whole-body QP, or the
analytic law of eqs. 9-11 sampled at the same period), built by ``Scenario.Build`` exactly as
``mm-drake simulate`` builds it, but tracking a :class:`~mm_drake.reference_filter.FilteredTargets`
that grows while the session runs: every :data:`FRAME_PERIOD` of simulated time the session
reads the page (the sliders' target, the buttons), appends the target to the trajectory if it
changed, advances Drake's ``Simulator`` (paced by ``set_target_realtime_rate``) and draws the
robot, the target, desired and actual frames and the status lines.

Replaying it. The target changes at multiples of the control period h, where the sampled
controller's updates end an integration step anyway, and a change at time T alters the
reference only after T; the simulator is set up by ``StartRun``, as ``Simulate`` sets it up. So
:meth:`TeleopSession.ReplayScenario`, the same scenario with the recorded targets as its
trajectory (kind ``"filtered_targets"``), run by ``mm-drake simulate --scenario`` (or
``Scenario.Run``), takes the same integration steps on the same right-hand side: it gives the
session's motion again (tested: the same logged samples, to the bit).

Ending it. The page's Stop button, Ctrl-C (SIGINT, in the main thread: the session ends after
the current :data:`FRAME_PERIOD` and keeps everything; a second Ctrl-C interrupts at once), a
duration, or a wall-clock budget. Nothing is lost on any of them: :meth:`TeleopSession.Result`
is the run's ``SimulationResult`` (the same logs and signals ``Simulate`` gives),
:meth:`TeleopSession.Save` writes it with the scenario file that replays it.

Units are SI (m, rad, s).
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from dataclasses import dataclass, replace
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

from mm_drake.reference_filter import FilteredTargets
from mm_drake.validation import Positive

if TYPE_CHECKING:
    from collections.abc import Callable

    from mm_drake.robots.robot import Robot
    from mm_drake.scenarios.scenario import Scenario
    from mm_drake.systems.closed_loop import ClosedLoop, SimulationResult
    from mm_drake.teleop.page import TeleopPage

__all__ = [
    "DEFAULT_FILTER_FREQUENCY",
    "FRAME_PERIOD",
    "SESSION_FILES",
    "STATUS_PERIOD",
    "SessionReport",
    "TeleopScenario",
    "TeleopSession",
]

#: ω [rad/s] of the target's reference filter by default: the examples' controller bandwidth
#: (ω_n = 2 rad/s), so that a step of the target asks the controller for no faster motion than
#: its own error dynamics; the reference is within 1 % of a step after 3.3 s.
DEFAULT_FILTER_FREQUENCY = 2.0
#: Simulated time [s] between two reads of the page and two drawings of the robot (~31 frames
#: per second at real time); rounded to a whole number of control periods.
FRAME_PERIOD = 0.032
#: Wall-clock time [s] between two updates of the status lines.
STATUS_PERIOD = 0.5
#: The scenario file, logs and summary :meth:`TeleopSession.Save` writes.
SESSION_FILES = ("scenario.yaml", "simulation.npz", "simulation.csv", "summary.json")


def TeleopScenario(scenario: Scenario) -> Scenario:
    """The scenario a session runs: ``scenario`` at rest at its q0 (no initial error or rate),
    its controller sampled (the analytic law at the QP's default period unless it has one), with
    loggers."""
    from mm_drake.control.qp import DEFAULT_CONTROL_PERIOD
    from mm_drake.scenarios.scenario import Scenario
    from mm_drake.systems.closed_loop import DEFAULT_LOG_PERIOD

    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be an mm_drake Scenario; got {type(scenario).__name__}")
    changes = {"eta0": None, "initial_task_error": None}
    if scenario.controller == "analytic" and scenario.control_period is None:
        changes["control_period"] = DEFAULT_CONTROL_PERIOD
    if scenario.log_period is None:
        changes["log_period"] = DEFAULT_LOG_PERIOD
    return replace(scenario, **changes)


@dataclass
class SessionReport:
    """How a session went: ``duration`` [s] simulated, ``wall_time`` [s] it took,
    ``realtime_rate`` the achieved rate (simulated / wall-clock time; the target rate is
    ``target_realtime_rate``), ``stopped_by`` (``"stop button"``, ``"Ctrl-C"``,
    ``"duration"``, ``"max_wall_time"``), ``target_changes`` (how often the target moved),
    ``frames`` (page updates)."""

    duration: float
    wall_time: float
    realtime_rate: float
    target_realtime_rate: float
    stopped_by: str
    target_changes: int
    frames: int

    def AsDict(self) -> dict:
        return dict(self.__dict__)


class _Interrupts:
    """Ctrl-C (SIGINT) counted instead of raised while the session runs, in the main thread
    (elsewhere Python delivers no signal); a second one raises KeyboardInterrupt at once."""

    def __init__(self):
        self.count = 0
        self._previous = None

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._Handle)
        return self

    def _Handle(self, signum, frame):
        self.count += 1
        if self.count > 1:
            raise KeyboardInterrupt

    def __exit__(self, *exc):
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
        return False


class TeleopSession:
    """A live session of ``scenario`` (see the module docstring).

    Args:
        scenario: a ``Scenario`` (its robot, q0, gains, null-space options, controller, QP
            options and scene; its trajectory and duration are not used): e.g.
            ``mm_drake.scenarios.default.RobotScenario("tiago")`` with ``controller="qp"``.
        robot: the scenario's robot, if made already.
        meshcat: the ``Meshcat`` to draw into (e.g. a notebook's); None starts one on the
            loopback interface only, on ``port`` (None: Drake's first free port from 7000; 0:
            any free port).
        filter_frequency: ω [rad/s] of the target's reference filter
            (:mod:`mm_drake.reference_filter`).
        realtime_rate: the simulator's target real-time rate (1: real time).
        frame_period: simulated time [s] between two reads and drawings of the page.

    Raises:
        ValueError: a bad scenario or option, or what building the closed loop refuses (a start
            outside the limits of the robot's description, ``StartRun``).
    """

    def __init__(self, scenario: Scenario, *, robot: Robot | None = None,
                 meshcat: Meshcat | None = None, port: int | None = None,
                 filter_frequency: float = DEFAULT_FILTER_FREQUENCY,
                 realtime_rate: float = 1.0, frame_period: float = FRAME_PERIOD) -> None:
        from mm_drake.systems.closed_loop import StartRun
        from mm_drake.teleop.page import TeleopPage

        self._scenario = scenario = TeleopScenario(scenario)
        self._realtime_rate = Positive("realtime_rate", realtime_rate, owner="TeleopSession")
        frame_period = Positive("frame_period", frame_period, "s", owner="TeleopSession")
        if port is not None and (isinstance(port, bool) or not isinstance(port, int)
                                 or not 0 <= port <= 65535):
            raise ValueError(f"TeleopSession: port must be None or an integer in [0, 65535]; "
                             f"got {port!r}")
        if meshcat is not None and not isinstance(meshcat, Meshcat):
            raise ValueError(f"TeleopSession: meshcat must be None or a pydrake.geometry.Meshcat;"
                             f" got {type(meshcat).__name__}")
        robot = robot if robot is not None else scenario.MakeRobot()
        self._robot = robot
        model = robot.model
        q0, _ = scenario.InitialState(model)
        self._q0 = q0
        self._trajectory = FilteredTargets(model.CalcPosture(q0), filter_frequency,
                                           rotation_rows=model.task.rotation_rows)
        self._closed_loop = scenario.Build(robot, trajectory=self._trajectory)
        self._start = StartRun(self._closed_loop, q0=q0, integrator=scenario.integrator,
                               accuracy=scenario.accuracy, limits=scenario.limits)
        self._period = self._closed_loop.control_period
        self._chunk = max(1, round(frame_period / self._period))
        self._meshcat = meshcat if meshcat is not None else Meshcat(
            MeshcatParams(host="localhost", port=port))
        self._X_start = model.CalcEndEffectorPose(q0)
        controller = self._closed_loop.controller
        self._constraint_names = getattr(controller, "constraint_names", None)
        ix, iy, _ = model.base.pose_indices()
        base = (float(q0[ix]), float(q0[iy]))
        self._page = TeleopPage(self._meshcat, robot, self._X_start,
                                scene=self._closed_loop.scene,
                                constraint_names=self._constraint_names,
                                focus=[(*base, 0.0), (*base, 1.0)])
        self._target = list(self._trajectory.start_posture)
        self._angular = [bool(a) and i not in model.task.rotation_rows
                         for i, a in enumerate(model.task.angular)]
        self._report = None
        self._result = None
        self._changes = 0
        self._wall = self._init_wall = 0.0
        self._X_target = self._X_start
        self._Show(0.0, (["ready: the sliders move the target (offsets from the start pose)"],
                         {}))

    # ---- what it is ------------------------------------------------------------------------
    @property
    def url(self) -> str:
        """The page's address (``http://localhost:PORT``)."""
        return self._meshcat.web_url()

    @property
    def meshcat(self) -> Meshcat:
        return self._meshcat

    @property
    def page(self) -> TeleopPage:
        """The :class:`~mm_drake.teleop.page.TeleopPage`."""
        return self._page

    @property
    def robot(self) -> Robot:
        return self._robot

    @property
    def closed_loop(self) -> ClosedLoop:
        return self._closed_loop

    @property
    def trajectory(self) -> FilteredTargets:
        """The filtered reference, growing as the target moves."""
        return self._trajectory

    @property
    def scenario(self) -> Scenario:
        """The scenario the session runs (:func:`TeleopScenario`)."""
        return self._scenario

    @property
    def q0(self) -> np.ndarray:
        return self._q0.copy()

    @property
    def report(self) -> SessionReport | None:
        """How the session went (None until :meth:`Run` returned)."""
        return self._report

    @property
    def time(self) -> float:
        """The simulated time [s] reached."""
        return self._start.simulator.get_context().get_time()

    # ---- running ---------------------------------------------------------------------------
    def Run(self, duration: float | None = None, *, max_wall_time: float | None = None,
            on_frame: Callable[[TeleopSession, float], object] | None = None) -> SessionReport:
        """Runs the session until the page's Stop button, Ctrl-C, ``duration`` [s] of
        simulated time (rounded up to a whole control period; None: no limit) or
        ``max_wall_time`` [s] (None: no limit); ``on_frame(session, t)`` is called before each
        read of the page (e.g. a script moving the target: ``session.page.SetOffset``).
        A session runs once, in the thread that made it (Drake's ``Meshcat`` answers only in
        the thread that created it). Returns the :class:`SessionReport`."""
        if self._report is not None:
            raise ValueError("TeleopSession.Run: the session has run; make a new TeleopSession")
        h, chunk = self._period, self._chunk
        total = None
        if duration is not None:
            duration = Positive("duration", duration, "s", owner="TeleopSession.Run")
            total = max(1, math.ceil(duration / h - 1e-9))
        if max_wall_time is not None:
            max_wall_time = Positive("max_wall_time", max_wall_time, "s",
                                     owner="TeleopSession.Run")
        simulator = self._start.simulator
        simulator.set_target_realtime_rate(self._realtime_rate)
        start = time.perf_counter()
        simulator.Initialize()
        self._init_wall = time.perf_counter() - start
        steps = frames = 0
        stopped_by = None
        status_wall = last_read = start = time.perf_counter()
        with _Interrupts() as interrupts:
            while True:
                t = steps * h
                if on_frame is not None:
                    on_frame(self, t)
                now = time.perf_counter()
                request = self._page.Read(now - last_read)
                last_read = now
                if request.stop:
                    stopped_by = "stop button"
                elif interrupts.count:
                    stopped_by = "Ctrl-C"
                elif total is not None and steps >= total:
                    stopped_by = "duration"
                elif max_wall_time is not None and now - start > max_wall_time:
                    stopped_by = "max_wall_time"
                if stopped_by is not None:
                    break
                self._SetTarget(t, request.offset)
                steps = steps + chunk if total is None else min(steps + chunk, total)
                simulator.AdvanceTo(steps * h)
                frames += 1
                now = time.perf_counter()
                status = None
                if now - status_wall >= STATUS_PERIOD:
                    status = self.Status(steps * h / (now - start))
                    status_wall = now
                self._Show(steps * h, status)
        self._wall = time.perf_counter() - start
        duration = steps * h
        self._report = SessionReport(
            duration=duration, wall_time=self._wall,
            realtime_rate=duration / self._wall if self._wall > 0 else math.inf,
            target_realtime_rate=self._realtime_rate, stopped_by=stopped_by,
            target_changes=self._changes, frames=frames)
        return self._report

    def _TargetPosture(self, offset):
        """The target's task coordinates (the start posture itself for no offset; angles
        unwrapped next to the last target's)."""
        from mm_drake.teleop.page import TargetPose

        if offset.IsExactlyIdentity():
            return list(self._trajectory.start_posture)
        X = TargetPose(self._X_start, offset)
        R = X.rotation().matrix().reshape(9).tolist()
        u = [float(v) for v in self._robot.model.task.CalcPosture(
            R, X.translation().tolist(), math.atan2, math.sqrt)]
        for i, angular in enumerate(self._angular):
            if angular:
                u[i] = self._target[i] + math.remainder(u[i] - self._target[i], 2 * math.pi)
        return u

    def _SetTarget(self, t, offset):
        from mm_drake.teleop.page import TargetPose

        u = self._TargetPosture(offset)
        self._changes += self._trajectory.SetTarget(t, u)
        self._target = u
        self._X_target = TargetPose(self._X_start, offset)

    def _Show(self, t, status):
        from mm_drake.teleop.page import DesiredPose
        from mm_drake.trajectories import EvalDesired

        model = self._robot.model
        context = self._start.simulator.get_context()
        plant = self._closed_loop.plant
        x = plant.GetOutputPort("state").Eval(plant.GetMyContextFromRoot(context))
        q = np.asarray(x)[:model.num_positions()]
        X_actual = model.CalcEndEffectorPose(q)
        r_d = EvalDesired(self._trajectory, t)[0]
        self._page.Show(q, DesiredPose(model.task.name, r_d, X_actual), X_actual,
                        self._X_target, t)
        if status is not None:
            self._page.SetStatus(*status)

    def Status(self, realtime_rate: float | None = None) -> tuple[list[str], dict[str, float]]:
        """The page's status now, once :meth:`Run` has started: (text lines, gauges). For the
        QP the lines say which constraints are active and which the last step relaxed, and the
        gauges (:data:`~mm_drake.teleop.page.GAUGES`) give the margin of each constraint group
        to its bound (``analysis.qp_plots.ConstraintMargins``: a share of the effort and speed
        limits and of the joints' ranges, the closest distance beyond d_min [m], at the end of
        its range when nothing is near) and the step's solve time [µs]; for the analytic law
        the line says that it keeps no limit. The last line is the time and ``realtime_rate``
        (the session's so far)."""
        rate = "" if realtime_rate is None else f", real time x{realtime_rate:.2f}"
        clock = f"t = {self.time:.1f} s{rate}"
        records = self._Records()
        if records is None or self._constraint_names is None:
            return ["analytic law: keeps no limit", clock], {}
        names = self._constraint_names
        active = [names[i] for i in np.flatnonzero(records["active"][0] > 0.5)]
        slack = [names[i] for i in np.flatnonzero(records["slack"][0] > 1e-9)]
        gauges = self._Margins(records)
        gauges["solve time us"] = float(records["solve_time"][0, 0]) * 1e6
        return [f"active: {_Names(active)}", f"relaxed: {_Names(slack)}", clock], gauges

    def _Records(self):
        from mm_drake.systems.sampled import ReadRecords

        controller = self._closed_loop.controller
        context = self._start.simulator.get_context()
        record = controller.GetOutputPort("record").Eval(controller.GetMyContextFromRoot(
            context))
        records = ReadRecords(controller.record_layout, np.asarray(record).reshape(1, -1))
        return records if "active" in records else None

    def _Margins(self, records):
        from mm_drake.analysis.qp_plots import ConstraintMargins

        controller = self._closed_loop.controller
        options = controller.options
        distance = (options.minimum_distance if self._closed_loop.scene is not None
                    and options.distances else None)
        margins = ConstraintMargins(SimpleNamespace(controller_records=records), self._robot,
                                    distance, controller.actuator_limits)
        out = {}
        for group, name in (("efforts", "effort margin %"), ("speeds", "speed margin %"),
                            ("joint_limits", "joint margin %")):
            if group in margins:
                out[name] = 100.0 * float(margins[group][0])
        if "distances" in margins:
            d = float(margins["distances"][0])
            out["clearance m"] = math.inf if math.isnan(d) else d  # nothing near
        return out

    # ---- after the run -----------------------------------------------------------------------
    def Result(self) -> SimulationResult:
        """The session's ``SimulationResult`` (``systems.closed_loop.CollectResult``: the logs
        and every signal, as ``Simulate`` gives them; ``stats["teleop"]`` the
        :class:`SessionReport`)."""
        if self._report is None:
            raise ValueError("TeleopSession.Result: the session has not run (Run first)")
        if self._result is None:
            from mm_drake.systems.closed_loop import CollectResult

            result = CollectResult(self._closed_loop, self._start,
                                   duration=self._report.duration, wall=self._wall,
                                   init_wall=self._init_wall)
            result.stats["teleop"] = self._report.AsDict()
            result.stats["filter_frequency"] = self._trajectory.frequency
            self._result = result
        return self._result

    def ReplayScenario(self) -> Scenario:
        """The scenario that replays the session: the session's scenario over its duration,
        from its q0 at rest, with the recorded targets as its trajectory (kind
        ``"filtered_targets"``); robot and scene files by absolute path."""
        from mm_drake.robots import PRESETS

        if self._report is None:
            raise ValueError("TeleopSession.ReplayScenario: the session has not run (Run first)")
        scenario = self._scenario
        changes = {"trajectory": self._trajectory.AsDict(), "duration": self._report.duration,
                   "q0": tuple(float(v) for v in self._q0), "eta0": None}
        if scenario.robot not in PRESETS:
            changes["robot"] = str(Path(scenario.robot).expanduser().resolve())
        if scenario.scene is not None:
            changes["scene"] = str(Path(scenario.scene).expanduser().resolve())
        return replace(scenario, **changes)

    def Save(self, folder: str | os.PathLike[str], *,
             html: str | os.PathLike[str] | None = None) -> list[Path]:
        """Writes the session to ``folder``: ``scenario.yaml`` (:meth:`ReplayScenario`:
        ``mm-drake simulate --scenario FOLDER/scenario.yaml`` replays it), the logs
        ``simulation.npz`` and ``simulation.csv`` (:meth:`Result`), ``summary.json`` (the
        simulate command's summary and the session's report); with ``html``, a Meshcat
        recording of the session there. Returns the paths."""
        from mm_drake.files import OutputFolder, WriteJsonFile
        from mm_drake.systems.run_metrics import Summarize

        folder = OutputFolder(folder, "teleop session folder")
        result = self.Result()
        replay = folder / "scenario.yaml"
        self.ReplayScenario().Save(replay, header=(
            f"A teleoperation session of {self._robot.name} ({self._report.duration:.3f} s, "
            f"{self._report.target_changes} target changes), written by mm-drake teleop.\n"
            f"Replay it: mm-drake simulate --scenario {replay}"))
        files = [replay, result.SaveNpz(folder / "simulation.npz"),
                 result.SaveCsv(folder / "simulation.csv")]
        if html is not None:
            files.append(self.SaveHtml(html))
        summary = Summarize(result, self._robot.model, self._robot)
        summary["teleop"] = self._report.AsDict()
        summary["teleop"]["filter_frequency"] = self._trajectory.frequency
        summary["teleop"]["replay"] = f"mm-drake simulate --scenario {replay}"
        summary["units"]["teleop"] = ("s for duration and wall_time; simulated s per wall-clock "
                                      "s for the rates; rad/s for filter_frequency")
        path = folder / "summary.json"
        summary["files"] = [str(f) for f in [*files, path]]
        WriteJsonFile(path, summary, "summary")
        files.append(path)
        return files

    def SaveHtml(self, path: str | os.PathLike[str]) -> Path:
        """A self-contained Meshcat recording of the session (``analysis.animation``'s
        animation: the robot, the scene, the desired and actual end-effector paths)."""
        from mm_drake.analysis.animation import SaveAnimationHtml

        result = self.Result()
        if len(result.times) < 2:
            raise ValueError("TeleopSession.SaveHtml: the session logged fewer than two samples "
                             "(it ran less than a log period)")
        names = self._robot.model.task_coordinate_names()
        columns = 3 if tuple(names[:3]) == ("x_E", "y_E", "z_E") else 2
        return SaveAnimationHtml(path, result.times, result.q, robot=self._robot,
                                 r_desired_path=result.r_d[:, :columns],
                                 r_actual_path=result.r[:, :columns],
                                 scene=self._closed_loop.scene)

    def Close(self, lines: list[str] | None = None) -> None:
        """Removes the page's controls (the robot and frames stay) and, for a Meshcat the
        session started, lets it stop once nothing else holds it."""
        if lines is None:
            lines = [f"session ended at t = {self.time:.2f} s"]
        self._page.Close(lines)


def _Names(names: list[str], limit: int = 30) -> str:
    """Constraint names grouped ("joint: a, b; speed: c"), at most ``limit`` characters."""
    if not names:
        return "none"
    groups = {}
    for name in names:
        group, _, member = name.partition(":")
        groups.setdefault(group, []).append(member)
    text = "; ".join(f"{g}: {', '.join(m)}" for g, m in groups.items())
    return text if len(text) <= limit else text[:limit - 1] + "…"
