"""Live teleoperation (mm_drake.teleop, ``mm-drake teleop``).

The browser test: ``mm-drake teleop`` starts headless on a loopback port (TIAGo, the
whole-body QP at 1 ms, a scene with a table), headless Chromium opens the page, the test moves
the target through the page itself (the sliders' own JavaScript, which sends the values to the
server as a user's drag does), watches the end effector follow on the page and in the saved
logs, takes a screenshot, reads the status lines, presses Stop, and replays the saved session
with ``mm-drake simulate --scenario``. Then Ctrl-C, sessions from Python (the pioneer, both
controllers, scripted through Meshcat's API) and the command's errors.
"""

import json
import math
import os
import queue
import re
import signal
import subprocess
import sys
import threading
import time
from dataclasses import replace

import numpy as np
import pytest
import yaml
from chromium_cdp import Chromium, RequireChromium
from matplotlib.image import imread
from pydrake.math import RigidTransform, RollPitchYaw

from mm_drake.cli import main
from mm_drake.kinematics.scalar import FLOAT
from mm_drake.kinematics.so3 import ExpSO3, LogSO3
from mm_drake.reference_filter import SettlingTime
from mm_drake.scenarios.default import RobotScenario
from mm_drake.teleop import GamepadCommand, TeleopSession
from mm_drake.teleop.page import GAUGES, STATUS_PREFIX, DesiredPose, TargetPose

#: The step the test gives the target through the page: x [m] and yaw [rad] offsets.
STEP_X, STEP_YAW = 0.15, 0.3
#: The end effector is within this of the target (position [m], rotation [rad]) ...
FOLLOW_POSITION, FOLLOW_ROTATION = 0.005, 0.005
#: ... within this simulated time [s] of the target's change: the reference filter's own
#: settling to that share of the step (ω = 2 rad/s: 2.6 s for the position, 2.9 s for the
#: rotation; the largest), plus 1 s for the controller's critically damped ω_n = 2 rad/s error,
#: which lags a moving reference by about 2/ω_n.
FOLLOW_TIME = max(SettlingTime(2.0, FOLLOW_POSITION / STEP_X),
                  SettlingTime(2.0, FOLLOW_ROTATION / STEP_YAW)) + 1.0
#: The achieved real-time rate the session must keep (the target is 1).
MIN_REALTIME_RATE = 0.95
#: The table: in view of the page's camera, beyond the QP's influence distance (0.3 m) from
#: TIAGo at its start, so that it is drawn and queried but not in the way.
TABLE = """name = "table"
[[obstacles]]
kind = "box"
name = "table"
size = [0.5, 0.9, 0.72]
xyz = [1.6, 0.35, 0.36]
"""
WINDOW = (800, 700)
#: Page updates per second: fewer than the default 31, because headless Chromium renders
#: TIAGo's meshes in software on cores it shares with the simulation (and, on this machine,
#: with other jobs); at 31 per second it fell up to 12 s behind the session when the machine
#: was loaded, at 10 it kept within a second.
FRAME_RATE = 10


def _LineReader(stream):
    """Lines of ``stream`` into a queue, read by a thread (a subprocess's stdout)."""
    lines = queue.Queue()

    def Read():
        for line in stream:
            lines.put(line)
        lines.put(None)

    threading.Thread(target=Read, daemon=True).start()
    return lines


def _WaitForLine(lines, pattern, timeout, seen):
    deadline = time.monotonic() + timeout
    while True:
        try:
            line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        except queue.Empty:
            raise TimeoutError(f"no line matching {pattern!r} within {timeout} s: "
                               f"{''.join(seen)}") from None
        if line is None:
            raise RuntimeError(f"the process ended before printing {pattern!r}: "
                               f"{''.join(seen)}")
        seen.append(line)
        match = re.search(pattern, line)
        if match:
            return match


def _Rest(lines, seen, timeout=30.0):
    """Every line the reader has left, up to the end of the stream."""
    deadline = time.monotonic() + timeout
    while True:
        line = lines.get(timeout=max(0.0, deadline - time.monotonic()))
        if line is None:
            return "".join(seen)
        seen.append(line)


def _Position(expression):
    """JavaScript: the translation of a Meshcat node's transform (column-major 4 x 4)."""
    return (f"Array.from(viewer.scene_tree.find({expression}).object.matrix.elements)"
            ".slice(12, 15)")


@pytest.fixture(scope="module")
def browser_run(tmp_path_factory):
    RequireChromium()
    tmp = tmp_path_factory.mktemp("teleop_browser")
    scene = tmp / "table.toml"
    scene.write_text(TABLE)
    out = tmp / "session"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    errors = tmp / "stderr.txt"
    with errors.open("w") as stderr:
        proc = subprocess.Popen(
            [sys.executable, "-m", "mm_drake", "teleop", "--robot", "tiago", "--scene",
             str(scene), "--port", "0", "--duration", "120", "--frame-rate", str(FRAME_RATE),
             "--out", str(out)],
            stdout=subprocess.PIPE, stderr=stderr, text=True, env=env, start_new_session=True)
    lines, seen = _LineReader(proc.stdout), []
    browser = None
    page = {}
    try:
        url = _WaitForLine(lines, r"open (http://localhost:\d+) ", 120, seen).group(1)
        browser = Chromium(tmp / "profile", WINDOW)
        session = browser.Open(url)
        browser.WaitFor(session, "typeof viewer !== 'undefined' && 'Stop' in "
                                 "viewer.gui_controllers && 'target_offset_x' in "
                                 "viewer.gui_controllers && viewer.scene_tree.find(['drake', "
                                 "'visualizer']).children && Object.keys(viewer.scene_tree."
                                 "find(['drake', 'visualizer']).children).length > 0",
                        90, "the controls and the robot")
        # The frames' poses arrive with the session's next drawing.
        page["start"] = browser.WaitFor(
            session, f"(function() {{ var a = {_Position(['teleop', 'actual'])}; "
                     "return Math.hypot(a[0], a[1], a[2]) > 0.1 ? a : null; })()", 30,
            "the end effector's frame")
        # Through the page: the sliders' controllers, whose onChange sends the value to the
        # server (as a drag does); the control panel opened for the screenshot.
        browser.Evaluate(session, f"""viewer.gui.open();
            var scene = viewer.gui.__folders && viewer.gui.__folders['Scene'];
            if (scene) scene.close();
            viewer.gui_controllers['target_offset_x'].setValue({STEP_X});
            viewer.gui_controllers['target_offset_yaw'].setValue({STEP_YAW}); true""")
        moved = time.monotonic()
        follows = (f"(function() {{ var a = {_Position(['teleop', 'actual'])}, "
                   f"t = {_Position(['teleop', 'target'])}; return Math.hypot(a[0] - t[0], "
                   "a[1] - t[1], a[2] - t[2]) < 0.01 && Math.abs(t[0] - "
                   f"{page['start'][0] + STEP_X}) < 2e-3; }})()")
        browser.WaitFor(session, follows, 90, "the end effector at the target")
        page["follow_wall_time"] = time.monotonic() - moved
        page["timeline"] = {"followed": time.monotonic() - moved}
        # The status lines are redrawn from the first that changed on (a delete, then an add,
        # each a message): read them when all are there, the time line last; the gauges are
        # sliders.
        page["end"], page["target"], page["labels"], page["gauges"] = browser.WaitFor(
            session, f"""(function() {{
            var labels = Array.from(document.querySelectorAll('.dg .property-name')).map(
                e => e.textContent);
            var status = labels.filter(x => x.startsWith('{STATUS_PREFIX}'));
            if (status.length < 3 || !status[status.length - 1].startsWith(
                '{STATUS_PREFIX}t = ')) return null;
            var gauges = {{}};
            {json.dumps(list(GAUGES))}.forEach(function(name) {{
                if (name in viewer.gui_controllers)
                    gauges[name] = viewer.gui_controllers[name].getValue(); }});
            return [{_Position(['teleop', 'actual'])}, {_Position(['teleop', 'target'])},
                    labels, gauges]; }})()""", 30, "the status")
        page["timeline"]["labels"] = time.monotonic() - moved
        page["screenshot"] = browser.Screenshot(session, tmp / "teleop.png")
        page["timeline"]["screenshot"] = time.monotonic() - moved
        # Stop once the logs can show the follow: FOLLOW_TIME after the change and a second
        # more (simulated time runs at the wall clock's rate here).
        time.sleep(max(0.0, FOLLOW_TIME + 1.0 - (time.monotonic() - moved)))
        browser.Evaluate(session, "viewer.gui_controllers['Stop'].fire(); true")
        stopped = time.monotonic()
        page["timeline"]["stop"] = stopped - moved
        proc.wait(timeout=120)
        page["stop_wall_time"] = time.monotonic() - stopped
    finally:
        if browser is not None:
            browser.Close()
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)  # the teleop process, only
            proc.wait()
    return dict(out=out, scene=scene, returncode=proc.returncode, stdout=_Rest(lines, seen),
                stderr=errors.read_text(), page=page, tmp=tmp)


def test_the_end_effector_follows_the_slider(browser_run):
    run = browser_run
    assert run["returncode"] == 0, run["stderr"]
    with open(run["out"] / "scenario.yaml") as f:
        trajectory = yaml.safe_load(f)["trajectory"]
    # The page's slider changes reached the session as target changes (x, then yaw: one or
    # two changes, as the session read them).
    times, targets = trajectory["times"], np.array(trajectory["targets"])
    assert 2 <= len(times) <= 3, times
    start, final = targets[0], targets[-1]
    assert final[:3] - start[:3] == pytest.approx([STEP_X, 0.0, 0.0], abs=1e-12)
    R_turn = (np.array(ExpSO3(list(final[3:]), FLOAT)).reshape(3, 3)
              @ np.array(ExpSO3(list(start[3:]), FLOAT)).reshape(3, 3).T)
    assert np.array(LogSO3(R_turn.reshape(9).tolist(), FLOAT)) == pytest.approx(
        [0.0, 0.0, STEP_YAW], abs=1e-12)  # a yaw about W's z
    # In the logs (simulated time): within FOLLOW_TIME of the last change the end effector is
    # within FOLLOW_POSITION and FOLLOW_ROTATION of the target, and stays there.
    logs = np.load(run["out"] / "simulation.npz")
    t, r = logs["times"], logs["r"]
    R_target = np.array(ExpSO3(list(final[3:]), FLOAT)).reshape(3, 3)
    position = np.linalg.norm(r[:, :3] - final[:3], axis=1)
    rotation = np.array([np.linalg.norm(LogSO3((R_target @ np.array(ExpSO3(list(x), FLOAT))
                                                .reshape(3, 3).T).reshape(9).tolist(), FLOAT))
                         for x in r[:, 3:]])
    change = times[-1]
    off = np.flatnonzero((position > FOLLOW_POSITION) | (rotation > FOLLOW_ROTATION))
    followed_after = t[off[-1]] + 0.01 - change if len(off) else 0.0
    print(f"\nteleop: the end effector within {FOLLOW_POSITION * 1e3:g} mm and "
          f"{FOLLOW_ROTATION * 1e3:g} mrad of the target {followed_after:.2f} s after its "
          f"change (allowed {FOLLOW_TIME:.2f} s); on the page within 1 cm after "
          f"{run['page']['follow_wall_time']:.1f} s of wall-clock time; the session ran "
          f"{t[-1] - change:.2f} s past the change (wall-clock times after the slider moved: "
          f"{run['page']['timeline']})")
    assert t[-1] - change > FOLLOW_TIME, "the session ended before the end effector could follow"
    assert followed_after <= FOLLOW_TIME
    # Before the change it held the start, to 1 mm: the QP weighs the null-space motion (the
    # joints pushed from their limits) against the task (QpOptions.posture_weight), so a
    # little of it shows in the end effector.
    before = t < times[1]
    held = np.max(np.linalg.norm(r[before, :3] - start[:3], axis=1))
    print(f"teleop: before the change the end effector held its start to {held * 1e3:.3f} mm")
    assert held < 1e-3
    # On the page: the actual frame moved by the step, to the target frame.
    page = run["page"]
    assert np.array(page["end"]) - page["start"] == pytest.approx([STEP_X, 0, 0], abs=0.01)
    assert np.linalg.norm(np.array(page["end"]) - page["target"]) < 0.01


def test_the_page_shows_the_robot_the_scene_and_the_constraints(browser_run):
    page = browser_run["page"]
    labels = page["labels"]
    for control in ("Stop", "Reset target", "target_offset_x", "target_offset_yaw"):
        assert control in labels
    status = [label[len(STATUS_PREFIX):] for label in labels if label.startswith(STATUS_PREFIX)]
    gauges = page["gauges"]
    print("\nteleop: the page's status lines:", *status, sep="\n  ")
    print("teleop: the page's gauges:", gauges)
    assert status[0].startswith("active: ") and status[1].startswith("relaxed: "), status
    assert re.fullmatch(r"t = \d+\.\d s, real time x\d\.\d\d", status[2]), status
    assert sorted(gauges) == sorted(GAUGES)
    for name in ("effort margin %", "speed margin %"):
        assert 0.0 < gauges[name] <= 100.0, gauges
    assert 0.0 < gauges["joint margin %"] <= 50.0
    assert gauges["clearance m"] == GAUGES["clearance m"][1]  # nothing near
    assert 0.0 < gauges["solve time us"] <= 1000.0
    img = np.round(255 * imread(page["screenshot"])[..., :3]).astype(np.int16)
    assert img.shape[:2] == (WINDOW[1], WINDOW[0])
    colours = len(np.unique(img.reshape(-1, 3), axis=0))
    # The table (its colour, mm_drake.scene.DEFAULT_OBSTACLE_RGBA, shaded) and TIAGo's orange
    # base ring are on the picture; Meshcat's background is a grey-blue gradient.
    brown = ((img[..., 0] - img[..., 2] > 25) & (img[..., 1] - img[..., 2] > 10)
             & (img[..., 0] < 200))
    orange = (img[..., 0] > 180) & (img[..., 1] > 60) & (img[..., 1] < 160) & (img[..., 2] < 60)
    print(f"teleop: screenshot {page['screenshot']}: {colours} colours, table {brown.sum()} "
          f"px, orange {orange.sum()} px")
    assert colours > 200
    assert brown.sum() > 2000
    assert orange.sum() > 300


def test_the_session_keeps_real_time_and_the_stop_button_ends_it(browser_run):
    run = browser_run
    assert run["returncode"] == 0, run["stderr"]
    stdout = run["stdout"]
    match = re.search(r"stopped by stop button at t = ([\d.]+) s after ([\d.]+) s: achieved "
                      r"real-time rate ([\d.]+) \(target 1\)", stdout)
    assert match, stdout
    rate = float(match.group(3))
    summary = json.loads((run["out"] / "summary.json").read_text())
    print(f"\nteleop: TIAGo under the QP at 1 ms with a scene, beside headless Chromium: "
          f"achieved real-time rate {rate:.4f} over {float(match.group(1)):.1f} s (target 1); "
          f"stopped {run['page']['stop_wall_time']:.1f} s after the Stop button, saved")
    assert summary["teleop"]["stopped_by"] == "stop button"
    assert summary["teleop"]["realtime_rate"] == pytest.approx(rate, abs=5e-4)
    assert rate >= MIN_REALTIME_RATE
    for name in ("scenario.yaml", "simulation.npz", "simulation.csv", "summary.json"):
        assert (run["out"] / name).is_file()
    assert "error" not in run["stderr"].lower(), run["stderr"]


def test_the_saved_session_replays_the_same_motion(browser_run, capsys):
    # The replay runs the same closed loop on the same targets, its steps ending where the
    # session's did (the control period's multiples): the same motion to round-off. Asserted
    # to 1e-9 (m, rad): differences in the integrator's step sequence alone would show at its
    # accuracy (1e-6) and above; measured 0 here.
    run = browser_run
    replay = run["tmp"] / "replay"
    assert main(["simulate", "--scenario", str(run["out"] / "scenario.yaml"), "--out",
                 str(replay), "--no-figures", "--no-progress"]) == 0
    live, again = np.load(run["out"] / "simulation.npz"), np.load(replay / "simulation.npz")
    assert np.array_equal(live["times"], again["times"])
    errors = {key: float(np.abs(live[key] - again[key]).max())
              for key in ("q", "eta", "r_d", "tau")}
    with capsys.disabled():
        print(f"\nteleop: the replay against the session, largest differences: {errors}")
    assert errors["q"] <= 1e-9 and errors["eta"] <= 1e-9 and errors["r_d"] <= 1e-12
    assert errors["tau"] <= 1e-6  # N, N m


# ---- without a browser -----------------------------------------------------------------------


def _PioneerScenario(**changes):
    return replace(RobotScenario("pioneer"), **changes)


def test_ctrl_c_ends_the_session_cleanly(tmp_path):
    out = tmp_path / "session"
    errors = tmp_path / "stderr.txt"
    with errors.open("w") as stderr:
        proc = subprocess.Popen(
            [sys.executable, "-m", "mm_drake", "teleop", "--robot", "pioneer", "--port", "0",
             "--out", str(out)], stdout=subprocess.PIPE, stderr=stderr, text=True,
            env=dict(os.environ, PYTHONUNBUFFERED="1"), start_new_session=True)
    lines, seen = _LineReader(proc.stdout), []
    try:
        _WaitForLine(lines, r"open http://localhost:\d+ ", 120, seen)
        time.sleep(1.5)
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    stdout = _Rest(lines, seen)
    stderr = errors.read_text()
    assert proc.returncode == 0, stderr
    assert re.search(r"stopped by Ctrl-C at t = [\d.]+ s", stdout), stdout
    assert "Traceback" not in stderr, stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["teleop"]["stopped_by"] == "Ctrl-C"
    assert summary["teleop"]["duration"] > 0.5


@pytest.mark.parametrize("controller", ["qp", "analytic"])
def test_a_session_from_python_follows_the_target_and_replays(controller):
    # The pioneer (planar pose x_E, y_E, φ_E) scripted through Meshcat's own slider API:
    # x + 0.2 m, yaw + 2.5 rad past ±π (the target's yaw is unwrapped next to the last: no
    # turn the wrong way round), then the Reset button's action at 6 s; the replay is the
    # same run.
    # At three times real time: the pacing holds the wall time to at least a third of the
    # simulated time (the pioneer runs at ~5x here when unpaced).
    session = TeleopSession(_PioneerScenario(controller=controller), port=0, realtime_rate=3.0)
    meshcat = session.meshcat
    assert session.url.startswith("http://localhost:")
    assert sorted(meshcat.GetSliderNames()) == ["target_offset_x", "target_offset_y",
                                                "target_offset_yaw"]

    def Script(s, t):
        if abs(t - 0.512) < 1e-9:
            meshcat.SetSliderValue("target_offset_x", 0.2)
            meshcat.SetSliderValue("target_offset_yaw", 2.5)
        if abs(t - 6.016) < 1e-9:
            s.page.ResetTarget()

    report = session.Run(duration=9.0, on_frame=Script)
    assert report.stopped_by == "duration" and report.duration == pytest.approx(9.0)
    assert report.wall_time >= 9.0 / 3.0 * 0.99 and report.realtime_rate <= 3.0 * 1.01
    traj = session.trajectory
    start = np.array(traj.start_posture)
    assert traj.times == pytest.approx([0.0, 0.512, 6.016], abs=1e-12)
    moved = np.array(traj.targets[1])
    assert moved - start == pytest.approx([0.2, 0.0, 2.5], abs=1e-12)  # not 2.5 − 2π
    assert traj.targets[2] == list(start)
    result = session.Result()

    def Off(r, target):  # φ_E = atan2(...) is wrapped; the target is not
        d = r - target
        d[2] = math.remainder(d[2], 2 * math.pi)
        return np.abs(d).max()

    i = np.searchsorted(result.times, 6.0)
    assert Off(result.r[i], moved) < 0.01  # followed (the yaw turned +2.5 rad, the short way)
    yaw_d = result.r_d[result.times <= 6.016, 2]
    assert np.all(np.diff(yaw_d) >= -1e-12)  # the reference turned one way, up ...
    assert yaw_d[-1] == pytest.approx(moved[2], abs=0.01)  # ... to 3.95 rad
    assert Off(result.r[-1], start) < 0.05  # on its way back after the reset
    lines, gauges = session.Status(1.0)
    assert lines[-1] == "t = 9.0 s, real time x1.00"
    if controller == "qp":
        assert lines[0].startswith("active: ") and lines[1].startswith("relaxed: ")
        # The pioneer's margins from its own description: efforts and speeds (its joints
        # turn without limits, and there is no scene: no joint or distance margin); the arm
        # holds itself up with a small share of its efforts (docs/constraints.md).
        assert sorted(gauges) == ["effort margin %", "solve time us", "speed margin %"]
        assert 50.0 < gauges["effort margin %"] <= 100.0
    else:
        assert lines[:-1] == ["analytic law: keeps no limit"] and gauges == {}
    again = session.ReplayScenario().Run()
    assert np.abs(again.q - result.q).max() <= 1e-9
    session.Close()
    assert "Stop" not in meshcat.GetButtonNames()
    assert meshcat.GetSliderNames() == []


def test_the_page_says_which_constraint_is_active():
    # A fast filter (ω = 6 rad/s) on a 2.5 rad yaw step asks the pioneer's wrist for more than
    # its 5.76 rad/s: the QP's speed barrier (η + T η̇ <= v, T = 50 ms) binds while the wrist
    # closes in on its limit, and the page says so: the line, and the speed gauge showing the
    # margin left, as the records do.
    session = TeleopSession(_PioneerScenario(controller="qp"), port=0, realtime_rate=4.0,
                            filter_frequency=6.0)
    meshcat, seen = session.meshcat, []

    def Script(s, t):
        if abs(t - 0.512) < 1e-9:
            meshcat.SetSliderValue("target_offset_yaw", 2.5)
        if 0.6 < t < 0.7:
            lines, gauges = s.Status()
            s.page.SetStatus(lines, gauges)
            seen.append((lines[0], meshcat.GetButtonNames(), gauges["speed margin %"],
                         meshcat.GetSliderValue("speed margin %")))

    session.Run(duration=1.0, on_frame=Script)
    assert seen
    for line, buttons, margin, shown in seen:
        assert line == "active: speed: theta5dot"
        assert STATUS_PREFIX + line in buttons
        assert abs(shown - margin) <= 0.5  # the gauge's step is 1 %
    assert min(margin for _, _, margin, _ in seen) < 20.0
    records = session.Result().controller_records
    names = session.closed_loop.controller.constraint_names
    assert [n for n, a in zip(names, records["active"].any(axis=0)) if a] == ["speed:theta5dot"]
    assert np.abs(session.Result().eta[:, 3]).max() <= 5.76 * (1 + 1e-6)


def test_save_writes_the_run_and_an_html_recording(tmp_path):
    session = TeleopSession(_PioneerScenario(controller="qp"), port=0)
    session.page.SetOffset(RigidTransform(RollPitchYaw(0, 0, 0.3), [0.0, 0.1, 0.0]))
    session.Run(duration=1.0)
    files = session.Save(tmp_path / "s", html=tmp_path / "s" / "teleop.html")
    assert sorted(f.name for f in files) == ["scenario.yaml", "simulation.csv",
                                             "simulation.npz", "summary.json", "teleop.html"]
    assert (tmp_path / "s" / "teleop.html").stat().st_size > 100_000
    summary = json.loads((tmp_path / "s" / "summary.json").read_text())
    assert summary["teleop"]["target_changes"] == 1
    assert summary["controller"]["kind"] == "qp"
    with pytest.raises(ValueError, match="the session has run"):
        session.Run(duration=1.0)


def test_gamepad_and_pose_helpers():
    assert GamepadCommand([]) == pytest.approx([0, 0, 0, 0])
    assert GamepadCommand([0.05, -0.05, 0.09, -0.02]) == pytest.approx([0, 0, 0, 0])  # dead zone
    v = GamepadCommand([1.0, -1.0, -0.5, -1.0])  # right, up; left; up
    assert v == pytest.approx([0.25, -0.25, 0.25, 0.3])
    X_start = RigidTransform(RollPitchYaw(0.1, -0.2, 0.3), [0.5, 0.2, 0.8])
    offset = RigidTransform(RollPitchYaw(0, 0, 0.4), [0.1, 0.0, -0.05])
    X = TargetPose(X_start, offset)
    assert X.translation() == pytest.approx([0.6, 0.2, 0.75])
    assert np.allclose(X.rotation().matrix(), RollPitchYaw(0, 0, 0.4).ToRotationMatrix()
                       .matrix() @ X_start.rotation().matrix(), atol=1e-15)
    X_actual = RigidTransform(RollPitchYaw(0.0, 0.0, 1.0), [0.3, 0.4, 0.237])
    X_d = DesiredPose("planar_pose", [0.5, 0.6, 1.5], X_actual)
    assert X_d.translation() == pytest.approx([0.5, 0.6, 0.237])
    assert math.atan2(X_d.rotation().matrix()[1, 0], X_d.rotation().matrix()[0, 0]) == (
        pytest.approx(1.5))
    r = [0.1, 0.2, 0.3, 0.4, -0.5, 0.6]
    X_d = DesiredPose("pose_so3", r, X_actual)
    assert np.allclose(X_d.rotation().matrix().reshape(9), ExpSO3(r[3:], FLOAT), atol=1e-15)


@pytest.mark.parametrize("argv, message", [
    (["--port", "70000"], r"--port: expected a port number in \[0, 65535\]"),
    (["--controller", "analytic", "--scene", "table.toml"], "--scene table.toml: the obstacles "
                                                            "are kept by the QP controller"),
    (["--duration", "-1"], "--duration: expected a finite number > 0"),
    (["--filter-frequency", "0"], "--filter-frequency: expected a finite number > 0"),
    (["--html", "x.txt"], "--html 'x.txt' must end in .html or .htm"),
    (["--robot", "nonesuch"], "unknown robot 'nonesuch'"),
])
def test_teleop_errors_are_one_line(argv, message, tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "table.toml").write_text(TABLE)
    try:
        status = main(["teleop", *argv, "--out", str(tmp_path / "out")])
    except SystemExit as exit:  # argparse's own errors
        status = exit.code
    err = capsys.readouterr().err
    assert status == 2
    assert re.search(message, err), err
    assert err.count("\n") == 1, err


def test_a_port_in_use_is_one_line(tmp_path, capsys):
    from pydrake.geometry import Meshcat, MeshcatParams

    taken = Meshcat(MeshcatParams(host="localhost", port=0))
    try:
        status = main(["teleop", "--robot", "pioneer", "--port", str(taken.port()), "--out",
                       str(tmp_path / "out")])
    finally:
        del taken
    err = capsys.readouterr().err
    assert status == 2
    assert err.startswith("mm-drake teleop: error: ") and err.count("\n") == 1, err
