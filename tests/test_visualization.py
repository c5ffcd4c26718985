"""mm_drake.analysis.sketch, animation and graphviz: the kinematic sketch, the Meshcat animation,
Graphviz diagrams.

The sketch is checked against the model itself: every triad starts at the frame's origin from
``CalcFramePoses`` and points along the frame's axes, and every joint axis is the axis column of
the geometric Jacobian (an independent path through the chain code). The animation is rendered
in headless Chromium with software WebGL; the checks are on the pixels: the robot's own pixels
(the difference from a render with the robot hidden) are many and colourful, and they move
between the animation's first and last instants.
"""

import gc
import os
import re
import shutil
import signal
import socket
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.image import imread
from pydrake.geometry import Meshcat, MeshcatParams
from pydrake.systems.framework import DiagramBuilder

from mm_drake.analysis.animation import (
    MESHCAT_PATHS_PREFIX,
    RecordMeshcatAnimation,
    SaveAnimationHtml,
)
from mm_drake.analysis.graphviz import DiagramToGraphviz
from mm_drake.analysis.sketch import BaseFootprint, DrawKinematicSketch, SaveKinematicSketch
from mm_drake.dynamics.multibody_plant import AddMobileManipulatorToBuilder
from mm_drake.kinematics.chain import PRISMATIC
from mm_drake.robots.pioneer_cyton import PIONEER_CYTON_5DOF_URDF, PioneerCyton5Dof

# Geometry is compared to round-off: a few dozen flops on numbers of order 1.
TOL = 1e-12

SKETCH_QS = [
    np.array([0.6, 0.4, 0.5, 0.7, -0.9]),
    np.array([-1.2, 2.0, -2.4, -1.1, 1.6]),
]


# ---- the kinematic sketch --------------------------------------------------------------------


def _LinesByGid(ax):
    return {line.get_gid(): line for line in ax.get_lines() if line.get_gid()}


@pytest.mark.parametrize("q", SKETCH_QS, ids=["q_a", "q_b"])
def test_sketch_triads_sit_at_the_model_frames(model, q):
    triad = 0.07
    ax = DrawKinematicSketch(model, q, triad_length=triad)
    lines = _LinesByGid(ax)
    poses = model.CalcFramePoses(q)
    names = model.chain.frame_names()
    assert len(poses) == len(names) == model.num_positions() + 2
    drawn = {g.split(":")[1] for g in lines if g.startswith("frame:")}
    assert drawn == set(names)
    for name, X in zip(names, poses):
        o, R = X.translation(), X.rotation().matrix()
        for k, axis in enumerate("xyz"):
            xs, ys, zs = lines[f"frame:{name}:{axis}"].get_data_3d()
            pts = np.column_stack([xs, ys, zs])
            assert pts.shape == (2, 3)
            np.testing.assert_allclose(pts[0], o, atol=TOL, err_msg=f"frame {name} origin")
            np.testing.assert_allclose(pts[1] - pts[0], triad * R[:, k], atol=TOL,
                                       err_msg=f"frame {name} axis {axis}")


@pytest.mark.parametrize("convention", ["standard", "modified"])
@pytest.mark.parametrize("q", SKETCH_QS, ids=["q_a", "q_b"])
def test_sketch_joint_axes_and_links_follow_the_chain(q, convention):
    model = PioneerCyton5Dof(convention=convention).model
    L = 0.12
    ax = DrawKinematicSketch(model, q, axis_length=L)
    lines = _LinesByGid(ax)
    # The Jacobian's angular column of a revolute joint is its axis u_i in W, and E's linear
    # column u_i x (p_WE - c_i) pins down the axis' line (c_i is the drawn axis' middle).
    J = model.CalcJacobian(q, "E")
    poses = model.CalcFramePoses(q)
    p_WE = poses[-1].translation()
    for i, joint in enumerate(model.chain.joints, start=1):
        if joint.kind == PRISMATIC:
            assert not any(g.startswith(f"joint:{i}:axis") for g in lines)
            continue
        u = J[:3, i - 1]
        xs, ys, zs = lines[f"joint:{i}:axis"].get_data_3d()
        a, b = np.column_stack([xs, ys, zs])
        np.testing.assert_allclose(b - a, L * u, atol=TOL)
        c = 0.5 * (a + b)
        np.testing.assert_allclose(np.cross(u, p_WE - c), J[3:, i - 1], atol=TOL)
    # Links join consecutive frame origins.
    origins = [X.translation() for X in poses]
    for i, name in enumerate(model.chain.frame_names()[1:], start=1):
        line = lines.get(f"link:{name}")
        if np.linalg.norm(origins[i] - origins[i - 1]) < 1e-9:
            assert line is None
            continue
        xs, ys, zs = line.get_data_3d()
        np.testing.assert_allclose(np.column_stack([xs, ys, zs]), [origins[i - 1], origins[i]],
                                   atol=TOL)


def test_sketch_base_footprint_at_the_base_pose(model):
    q = SKETCH_QS[0]
    fp = BaseFootprint()
    lines = _LinesByGid(DrawKinematicSketch(model, q, base_footprint=fp))
    xs, ys, zs = lines["base:footprint"].get_data_3d()
    corners = np.column_stack([xs, ys, zs])[:4]
    x, y, phi = q[:3]
    heading = np.array([np.cos(phi), np.sin(phi), 0.0])
    np.testing.assert_allclose(corners.mean(axis=0), [x, y, 0.0] + fp.body_center_x * heading,
                               atol=TOL)
    sides = np.linalg.norm(np.diff(np.vstack([corners, corners[:1]]), axis=0), axis=1)
    np.testing.assert_allclose(sorted(sides), sorted([fp.length, fp.length, fp.width, fp.width]),
                               atol=TOL)
    assert lines.get("base:footprint") is not None
    no_base = _LinesByGid(DrawKinematicSketch(model, q, base_footprint=None))
    assert not any(g.startswith("base:") for g in no_base)


def _Vertices3D(collection):
    """Every vertex of a Poly3DCollection's polygons, in W (matplotlib keeps them in a padded
    array with a mask of the padding, ``_faces`` and ``_invalid_vertices``)."""
    faces = np.asarray(collection._faces)
    invalid = np.asarray(collection._invalid_vertices, dtype=bool)
    if invalid.shape == faces.shape[:2]:
        return faces[~invalid]
    return faces.reshape(-1, 3)


@pytest.mark.parametrize("q", SKETCH_QS, ids=["q_a", "q_b"])
def test_sketch_wheels_are_cylinders_on_the_axle(model, q):
    fp = BaseFootprint()
    ax = DrawKinematicSketch(model, q, base_footprint=fp)
    wheels = {c.get_gid(): c for c in ax.collections if (c.get_gid() or "").startswith(
        "base:wheel:")}
    assert sorted(wheels) == ["base:wheel:caster", "base:wheel:left", "base:wheel:left:tread",
                              "base:wheel:right", "base:wheel:right:tread"]
    x, y, phi = q[:3]
    axle = np.array([-np.sin(phi), np.cos(phi), 0.0])  # the base's y axis in W
    forward = np.array([np.cos(phi), np.sin(phi), 0.0])
    for side, sign in (("left", 1.0), ("right", -1.0)):
        center = np.array([x, y, fp.wheel_radius]) + sign * fp.wheel_track / 2 * axle
        for gid in (f"base:wheel:{side}", f"base:wheel:{side}:tread"):
            d = _Vertices3D(wheels[gid]) - center
            along = d @ axle
            radial = np.linalg.norm(d - np.outer(along, axle), axis=1)
            # A cylinder about the axle: rims of the wheel's radius at ± half its width.
            np.testing.assert_allclose(radial, fp.wheel_radius, atol=TOL, err_msg=gid)
            np.testing.assert_allclose(np.abs(along), fp.wheel_width / 2, atol=TOL,
                                       err_msg=gid)
            assert along.min() < 0 < along.max()
            np.testing.assert_allclose((d + center)[:, 2].min(), 0.0, atol=1e-3)  # floor
    caster = _Vertices3D(wheels["base:wheel:caster"])
    np.testing.assert_allclose(caster.mean(axis=0), np.array([x, y, fp.caster_radius])
                               + fp.caster_x * forward, atol=TOL)


@pytest.mark.parametrize("view", ["3d", "top"])
def test_sketch_has_one_scale_on_all_axes(model, view):
    ax = DrawKinematicSketch(model, SKETCH_QS[0], view=view)
    spans = np.array([np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()), np.ptp(ax.get_zlim())])
    aspect = np.array(ax.get_box_aspect())
    np.testing.assert_allclose(aspect / aspect[0], spans / spans[0], rtol=1e-12)
    assert ax.get_proj() is not None and ax._focal_length == np.inf  # orthographic


def test_sketch_top_view_and_given_axes(model):
    fig = Figure()
    ax = fig.add_subplot(projection="3d")
    out = DrawKinematicSketch(model, SKETCH_QS[1], ax, view="top")
    assert out is ax
    assert ax.elev == 90.0
    # Equal scale: the box aspect keeps every span in proportion.
    (x0, x1), (y0, y1), (z0, z1) = ax.get_xlim(), ax.get_ylim(), ax.get_zlim()
    aspect = ax.get_box_aspect()
    assert aspect[1] / aspect[0] == pytest.approx((y1 - y0) / (x1 - x0))
    assert aspect[2] / aspect[0] == pytest.approx((z1 - z0) / (x1 - x0))


@pytest.mark.parametrize("q", SKETCH_QS, ids=["q_a", "q_b"])
def test_save_sketch_png_and_svg(model, q, tmp_path):
    png = SaveKinematicSketch(model, q, tmp_path / "sketch.png")
    svg = SaveKinematicSketch(model, q, tmp_path / "sub" / "sketch.svg", view="top")
    data = png.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
    img = imread(png)
    assert img.shape[0] > 300 and img.shape[1] > 300
    text = svg.read_text()
    assert "<svg" in text and len(text) > 20_000


def test_sketch_rejects_bad_input(model, tmp_path):
    with pytest.raises(ValueError, match=r"shape \(5,\)"):
        DrawKinematicSketch(model, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        DrawKinematicSketch(model, [0.0, np.nan, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match="MobileManipulatorModel"):
        DrawKinematicSketch("robot", np.zeros(5))
    with pytest.raises(ValueError, match="3-D Axes"):
        DrawKinematicSketch(model, np.zeros(5), Figure().add_subplot())
    with pytest.raises(ValueError, match="view"):
        DrawKinematicSketch(model, np.zeros(5), view="side")
    with pytest.raises(ValueError, match=r"\.png or \.svg"):
        SaveKinematicSketch(model, np.zeros(5), tmp_path / "sketch.jpg")
    with pytest.raises(ValueError, match="width"):
        BaseFootprint(width=-0.1)


# ---- the Meshcat animation ---------------------------------------------------------------------

DURATION = 2.0  # s
NUM_SAMPLES = 81


def _Eta(t):
    """η = (v, φ̇, θ̇4, θ̇5): drive forward and turn left while the arm sweeps."""
    return np.array([0.35, 0.6, 1.2 * np.cos(2.0 * t), -1.0 * np.sin(2.0 * t)])


def _NonholonomicMotion(model):
    """q(t) from q̇ = S(q) η(t) (eq. 2), RK4 on the sample grid, from q = 0."""
    times = np.linspace(0.0, DURATION, NUM_SAMPLES)

    def Qdot(t, q):
        return model.CalcS(q) @ _Eta(t)

    q = np.zeros(model.num_positions())
    samples = [q]
    for t, h in zip(times[:-1], np.diff(times)):
        k1 = Qdot(t, q)
        k2 = Qdot(t + h / 2, q + h / 2 * k1)
        k3 = Qdot(t + h / 2, q + h / 2 * k2)
        k4 = Qdot(t + h, q + h * k3)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        samples.append(q)
    return times, np.array(samples)


@pytest.fixture(scope="module")
def motion(model):
    times, Q = _NonholonomicMotion(model)
    r_actual = np.array([model.CalcEndEffectorPose(q).translation() for q in Q])
    # A "desired" path beside the actual one, given as (x, y) only: drawn at E's height.
    r_desired = r_actual[:, :2] + [0.0, 0.03]
    return times, Q, r_desired, r_actual


def test_synthetic_motion_obeys_the_wheels(model, motion):
    times, Q, _, _ = motion
    # A(q)^T q̇ = ẋ sin φ - ẏ cos φ = 0 (eq. 12), q̇ by central differences: O(h²) ≈ 1e-4.
    h = times[1] - times[0]
    qdot = (Q[2:] - Q[:-2]) / (2 * h)
    residual = [model.CalcA(q)[:, 0] @ v for q, v in zip(Q[1:-1], qdot)]
    assert np.max(np.abs(residual)) < 1e-3
    assert np.linalg.norm(Q[-1, :2]) > 0.5 and Q[-1, 2] > 1.0  # it really drove and turned


def _ListeningAddresses(port):
    """Local addresses (hex, as in /proc/net/tcp*) of the sockets listening on ``port``."""
    found = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            local, state = row.split()[1], row.split()[3]
            address, hex_port = local.split(":")
            if state == "0A" and int(hex_port, 16) == port:  # 0A: LISTEN
                found.append(address)
    return found


LOOPBACK = {"0100007F", "00000000000000000000000001000000"}  # 127.0.0.1, ::1


@pytest.fixture(scope="module")
def recording(robot, motion):
    times, Q, r_desired, r_actual = motion
    start = time.perf_counter()
    meshcat, html = RecordMeshcatAnimation(times, Q, robot=robot, r_desired_path=r_desired,
                                           r_actual_path=r_actual)
    elapsed = time.perf_counter() - start
    port = meshcat.port()
    listening = _ListeningAddresses(port)
    has_paths = [meshcat.HasPath(f"{MESHCAT_PATHS_PREFIX}/{name}")
                 for name in ("desired", "actual")]
    del meshcat
    gc.collect()
    return dict(html=html, port=port, listening=listening, has_paths=has_paths,
                seconds=elapsed)


def test_animation_html_is_self_contained(recording):
    html = recording["html"]
    assert len(html) > 100_000
    external = re.findall(r"<(?:script|link|img|iframe|source)\b[^>]*\b(?:src|href)\s*=\s*"
                          r"[\"']?\s*(?:https?:)?//", html, flags=re.IGNORECASE)
    assert external == []
    assert not re.search(r"@import\s+url\(\s*[\"']?https?://", html)
    assert not re.search(r"fetch\(\s*[\"']https?://", html)
    assert re.search(r"fetch\(\"data:application/octet-binary;base64,", html)
    assert recording["seconds"] < 10


def test_meshcat_server_is_local_and_stopped(recording):
    if not Path("/proc/net/tcp").exists():
        pytest.skip("no /proc/net/tcp to read the listening sockets from")
    assert recording["listening"], "Meshcat was not listening on its port"
    assert set(recording["listening"]) <= LOOPBACK, recording["listening"]
    assert recording["has_paths"] == [True, True]
    # After `del meshcat` nothing listens any more: the diagram kept no reference to it.
    assert _ListeningAddresses(recording["port"]) == []
    with socket.socket() as s, pytest.raises(OSError):
        s.settimeout(2.0)
        s.connect(("127.0.0.1", recording["port"]))


def test_existing_meshcat_is_used_and_kept(robot, motion, tmp_path):
    times, Q, r_desired, _ = motion
    meshcat = Meshcat(MeshcatParams(host="localhost"))
    try:
        same, html = RecordMeshcatAnimation(times[:5], Q[:5], robot=robot,
                                            r_desired_path=r_desired[:5], meshcat=meshcat)
        assert same is meshcat
        assert meshcat.HasPath(f"{MESHCAT_PATHS_PREFIX}/desired")
        assert not meshcat.HasPath(f"{MESHCAT_PATHS_PREFIX}/actual")
        assert len(html) > 100_000
    finally:
        del meshcat, same
        gc.collect()
    path = SaveAnimationHtml(tmp_path / "short.html", times[:5], Q[:5], robot=robot)
    assert path.stat().st_size > 100_000


def test_animation_rejects_bad_input(robot, motion, tmp_path):
    times, Q, r_desired, _ = motion
    cases = [
        (dict(times=times[:1], q_samples=Q[:1]), "at least 2"),
        (dict(times=times[::-1], q_samples=Q), "strictly increasing"),
        (dict(times=np.r_[times[:-1], np.inf], q_samples=Q), "finite"),
        (dict(times=times, q_samples=Q.T), "transposed"),
        (dict(times=times, q_samples=Q[:, :4]), r"\(81, 5\)"),
        (dict(times=times, q_samples=np.where(Q > 0.5, np.nan, Q)), "finite"),
        (dict(times=times, q_samples=Q, r_desired_path=r_desired[:, :1]), "N x 2"),
        (dict(times=times, q_samples=Q, r_actual_path=np.full((4, 3), np.nan)), "finite"),
        (dict(times=times, q_samples=Q, meshcat="localhost"), "Meshcat"),
        (dict(times=times, q_samples=Q, frames_per_second=0), "frames_per_second"),
        (dict(times=times, q_samples=Q, camera_pose=[[0, 0, 1], [0, 0, 1]]), "camera_pose"),
    ]
    for kwargs, message in cases:
        with pytest.raises(ValueError, match=message):
            RecordMeshcatAnimation(kwargs.pop("times"), kwargs.pop("q_samples"), robot=robot,
                                   **kwargs)
    with pytest.raises(ValueError, match="robot must be an mm_drake Robot"):
        RecordMeshcatAnimation(times, Q, robot=robot.model)
    with pytest.raises(ValueError, match=r"\.html"):
        SaveAnimationHtml(tmp_path / "a.txt", times, Q, robot=robot)


# -- rendering in headless Chromium --

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_TIMEOUT = 60.0  # s per screenshot (about 4 s here)
WINDOW = (800, 600)


def _RequireChromium():
    if os.path.exists(CHROMIUM):
        return CHROMIUM
    if os.environ.get("CI"):
        pytest.fail(f"{CHROMIUM} is missing in CI (.ci/run installs Debian's chromium)")
    pytest.skip(f"{CHROMIUM} not installed (apt-get install chromium)")


def _HtmlAtTime(html, t, hide_robot=False):
    """A copy of Meshcat's page that stops the animation at time t (s), optionally with the robot
    hidden, and hides the controls once done (their absence shows the script ran). Meshcat's
    world triad (/Axes) is hidden too: its red-to-yellow x axis would pass for the orange path.

    ``viewer`` is the global MeshCat.Viewer of Drake's static page; the scene commands arrive by
    asynchronous fetches of data: URLs, so the script waits for the animation's clips.
    """
    hide = 'viewer.set_property(["drake", "visualizer"], "visible", false);' if hide_robot else ""
    script = f"""<script>
(function() {{
  var id = setInterval(function() {{
    var a = viewer.animator;
    if (!a || a.actions.length === 0) return;
    clearInterval(id);
    a.pause();
    a.actions.forEach(function(x) {{ x.play(); }});
    a.seek({t!r});
    {hide}
    viewer.set_property(["Axes"], "visible", false);
    document.querySelectorAll(".dg").forEach(function(e) {{ e.style.display = "none"; }});
    viewer.set_dirty();
  }}, 20);
}})();
</script>
"""
    k = html.rfind("</body>")
    assert k > 0
    return html[:k] + script + html[k:]


def _Screenshot(chromium, html_path, png_path, tmp_path):
    profile = tmp_path / f"profile_{png_path.stem}"
    args = [
        chromium, "--headless", "--no-sandbox",
        "--use-gl=angle", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
        "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run", "--no-default-browser-check",
        # The page is a local file: no name needs resolving, so resolve none.
        "--host-resolver-rules=MAP * ~NOTFOUND",
        f"--user-data-dir={profile}", f"--window-size={WINDOW[0]},{WINDOW[1]}",
        "--hide-scrollbars", "--virtual-time-budget=4000",
        f"--screenshot={png_path}", html_path.as_uri(),
    ]
    env = dict(os.environ, HOME=str(tmp_path))
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env,
                            start_new_session=True)
    try:
        out, err = proc.communicate(timeout=CHROMIUM_TIMEOUT)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)  # the browser and its helper processes, only
        proc.communicate()
        pytest.fail(f"Chromium took more than {CHROMIUM_TIMEOUT} s on {html_path}")
    assert proc.returncode == 0, err.decode(errors="replace")[-2000:]
    assert png_path.is_file(), err.decode(errors="replace")[-2000:]
    img = imread(png_path)
    return np.round(255 * img[..., :3]).astype(np.int16)


@pytest.fixture(scope="module")
def screenshots(recording, tmp_path_factory):
    chromium = _RequireChromium()
    tmp_path = tmp_path_factory.mktemp("meshcat_screens")
    shots = {}
    for name, t, hide in (("start", 0.0, False), ("end", DURATION, False),
                          ("background", 0.0, True)):
        html_path = tmp_path / f"{name}.html"
        html_path.write_text(_HtmlAtTime(recording["html"], t, hide), encoding="utf-8")
        shots[name] = _Screenshot(chromium, html_path, tmp_path / f"{name}.png", tmp_path)
    shots["dir"] = tmp_path
    return shots


def _RobotMask(img, background):
    return np.max(np.abs(img - background), axis=2) > 20


def _DistinctColours(img, mask=None):
    pixels = img.reshape(-1, 3) if mask is None else img[mask]
    return len(np.unique(pixels, axis=0))


def test_rendered_robot_is_visible_and_moves(screenshots):
    start, end, background = screenshots["start"], screenshots["end"], screenshots["background"]
    assert start.shape == end.shape == background.shape == (WINDOW[1], WINDOW[0], 3)
    # The seek script ran: the controls' black bar (top right) is gone.
    for img in (start, end, background):
        assert img[:20, -240:].mean() > 100
    # The scene is drawn (sky gradient, grid, lines), and the robot on top of it.
    assert _DistinctColours(background) > 100
    n_pixels = start.shape[0] * start.shape[1]
    robot = {name: _RobotMask(screenshots[name], background) for name in ("start", "end")}
    for name, mask in robot.items():
        assert mask.sum() > 0.01 * n_pixels, f"robot hardly visible at the {name}"
        assert _DistinctColours(screenshots[name], mask) > 200
        # The body is red (Pioneer red), the links light grey/white.
        px = screenshots[name][mask]
        assert np.sum((px[:, 0] > 120) & (px[:, 0] > 2 * px[:, 1])) > 0.002 * n_pixels
    # It moves: its pixels at the end overlap little with those at the start.
    overlap = np.sum(robot["start"] & robot["end"]) / np.sum(robot["start"] | robot["end"])
    assert overlap < 0.5
    changed = np.max(np.abs(start - end), axis=2) > 20
    assert changed.sum() > 0.01 * n_pixels


def test_rendered_paths_are_drawn(screenshots):
    # The desired path (blue) and the actual one (orange) are unlit lines; look for pixels of
    # roughly their colours in the render without the robot.
    img = screenshots["background"]
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    blue = (b > 150) & (b > r + 80) & (b > g + 40)
    orange = (r > 150) & (r > b + 80) & (g > b + 30)
    assert blue.sum() > 50 and orange.sum() > 50


# ---- Graphviz ----------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def small_diagram():
    builder = DiagramBuilder()
    AddMobileManipulatorToBuilder(builder, PIONEER_CYTON_5DOF_URDF)
    return builder.Build()


def _RequireDot():
    if shutil.which("dot"):
        return
    if os.environ.get("CI"):
        pytest.fail("Graphviz's dot is missing in CI (.ci/run installs graphviz)")
    pytest.skip("Graphviz's dot not installed (apt-get install graphviz)")


def test_graphviz_dot_and_svg(small_diagram, tmp_path):
    _RequireDot()
    files = DiagramToGraphviz(small_diagram, tmp_path / "d" / "diagram.dot", max_depth=1)
    assert files.dot_path.read_text().lstrip().startswith("digraph")
    assert "MultibodyPlant" in files.dot_path.read_text()
    assert files.svg_path == tmp_path / "d" / "diagram.svg"
    assert files.svg_skipped_reason is None
    svg = files.svg_path.read_text()
    assert "<svg" in svg and "SceneGraph" in svg
    other = DiagramToGraphviz(small_diagram, tmp_path / "a.dot", tmp_path / "b" / "c.svg")
    assert other.svg_path.is_file()


def test_graphviz_without_dot_writes_dot_only(small_diagram, tmp_path, monkeypatch):
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.warns(UserWarning, match="dot"):
        files = DiagramToGraphviz(small_diagram, tmp_path / "diagram.dot")
    assert files.dot_path.is_file() and files.svg_path is None
    assert "not found on PATH" in files.svg_skipped_reason
    assert not (tmp_path / "diagram.svg").exists()


def test_graphviz_failing_dot_raises(small_diagram, tmp_path, monkeypatch):
    fake = tmp_path / "bin" / "dot"
    fake.parent.mkdir()
    fake.write_text("#!/bin/sh\necho 'syntax error in line 1' >&2\nexit 3\n")
    fake.chmod(0o755)
    monkeypatch.setenv("PATH", str(fake.parent))
    with pytest.raises(RuntimeError, match=r"exit code 3.*syntax error"):
        DiagramToGraphviz(small_diagram, tmp_path / "diagram.dot")
    with pytest.raises(ValueError, match="max_depth"):
        DiagramToGraphviz(small_diagram, tmp_path / "diagram.dot", max_depth=-1)
    with pytest.raises(ValueError, match="Drake System"):
        DiagramToGraphviz(object(), tmp_path / "diagram.dot")
