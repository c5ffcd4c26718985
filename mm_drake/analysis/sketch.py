"""The kinematic sketch (the paper's Figure 1), drawn with matplotlib from the model itself
(``MobileManipulatorModel.CalcFramePoses(q)`` and the chain's joints) for any q: frames {0} … {n}
and E as triads (x red, y green, z blue), the joint axes, the links between the frame origins,
and the base's footprint and wheels (:func:`DrawKinematicSketch`, :func:`SaveKinematicSketch`).

Frames (monogram notation, as in ``chain.py``): W the world (the floor, z up), 0 … n the DH
frames, E the end effector; ``X_WF`` the pose of frame F in W. Units are SI (m, rad, s).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from matplotlib.figure import Figure
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from mm_drake.analysis.plots import SaveFigureDeterministically
from mm_drake.kinematics.chain import PRISMATIC, STANDARD
from mm_drake.kinematics.model import MobileManipulatorModel

if TYPE_CHECKING:

    import numpy.typing as npt
    from mpl_toolkits.mplot3d import Axes3D


__all__ = [
    "BaseFootprint",
    "DrawKinematicSketch",
    "SaveKinematicSketch",
]

# Colours of the triads' axes x, y, z (red, green, blue), as in Drake and Meshcat.
_AXIS_COLORS = ("tab:red", "tab:green", "tab:blue")
_AXIS_NAMES = ("x", "y", "z")




@dataclass(frozen=True)
class BaseFootprint:
    """The sizes of the wheeled base drawn in the kinematic sketch (m), in the base's own frame:
    x forward along the heading, y to the left, origin on the floor below the midpoint of the
    drive wheels' axle.

    Defaults are those of the Pioneer 3-DX as in ``urdf/pioneer_cyton_5dof.urdf``: the published
    body envelope 455 × 381 × 237 mm and 195 mm drive wheels; the body's 45 mm offset behind the
    axle, the 48 mm wheel width (outer faces flush with the envelope) and the rear caster are
    the URDF's estimates. Set ``wheel_radius`` or ``caster_radius`` to 0 to leave them out.
    """

    length: float = 0.455
    width: float = 0.381
    height: float = 0.237
    body_center_x: float = -0.045
    wheel_radius: float = 0.0975
    wheel_width: float = 0.048
    wheel_track: float = 0.333  # distance between the drive wheels' centres (2 × 0.1665)
    caster_x: float = -0.2
    caster_radius: float = 0.0375

    def __post_init__(self):
        for name in ("length", "width", "height"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f"BaseFootprint.{name} must be a finite length > 0 m; "
                                 f"got {value!r}")
        for name in ("body_center_x", "wheel_radius", "wheel_width", "wheel_track", "caster_x",
                     "caster_radius"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"BaseFootprint.{name} must be a finite number (m); "
                                 f"got {value!r}")
        for name in ("wheel_radius", "wheel_width", "wheel_track", "caster_radius"):
            if getattr(self, name) < 0:
                raise ValueError(f"BaseFootprint.{name} must be >= 0 m; "
                                 f"got {getattr(self, name)!r}")


def _CheckModelAndQ(model, q):
    if not isinstance(model, MobileManipulatorModel):
        raise ValueError(
            f"model must be a MobileManipulatorModel (e.g. PioneerCyton5Dof()); "
            f"got {type(model).__name__}"
        )
    n = model.num_positions()
    try:
        q = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as err:
        raise ValueError(f"q must be {n} real numbers {model.position_names()}: {err}") from err
    if q.shape != (n,):
        raise ValueError(
            f"q must have shape ({n},), the coordinates {model.position_names()}; "
            f"got shape {q.shape}"
        )
    if not np.all(np.isfinite(q)):
        raise ValueError(f"q must be finite; got {q}")
    return q


def _JointAxes(model, poses):
    """For joints 1 … n: (u_i, c_i) the joint's axis and a point on it, both in W.

    Standard DH: joint i moves about/along z_{i-1} through o_{i-1}; modified: z_i through o_i.
    """
    standard = model.chain.convention == STANDARD
    axes = []
    for i in range(1, model.num_positions() + 1):
        X = poses[i - 1] if standard else poses[i]
        axes.append((X.rotation().matrix()[:, 2].copy(), X.translation().copy()))
    return axes


def _BasePlanarPose(model, q, axes):
    """(p_WA, heading): the point on the floor below the drive axle's midpoint, and φ.

    Changing φ alone keeps the base's reference point (x, y) in place, so the heading joint's
    (vertical) axis passes through it; the reference point is ``reference_offset`` ahead of the
    axle's midpoint for a differential drive (0 for the paper's robot). φ is the heading by the
    base's kinematic model (ẋ = v cos φ, ẏ = v sin φ).
    """
    _, _, iphi = model.base.pose_indices()
    heading = float(q[iphi])
    _, c = axes[iphi]
    offset = float(getattr(model.base, "reference_offset", 0.0))
    p = np.array([c[0] - offset * math.cos(heading), c[1] - offset * math.sin(heading), 0.0])
    return p, heading


def _PerpendicularBasis(u):
    u = u / np.linalg.norm(u)
    helper = np.array([1.0, 0.0, 0.0]) if abs(u[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(u, helper)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(u, e1)


def _GroupCoincident(points, names, tol=1e-9):
    groups = []
    for p, name in zip(points, names):
        for g in groups:
            if np.linalg.norm(g[0] - p) <= tol:
                g[1].append(name)
                break
        else:
            groups.append((p, [name]))
    return groups


def _DrawBase(ax, p_WA, heading, fp: BaseFootprint, bounds):
    c, s = math.cos(heading), math.sin(heading)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def ToWorld(points_A):
        return p_WA + np.asarray(points_A) @ R.T

    # Body: a box from the floor to the deck.
    x0 = fp.body_center_x - fp.length / 2
    x1 = fp.body_center_x + fp.length / 2
    y0, y1 = -fp.width / 2, fp.width / 2
    corners = np.array([[x, y, z] for z in (0.0, fp.height) for y in (y0, y1) for x in (x0, x1)])
    V = ToWorld(corners)
    faces = [[0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5]]
    body = Poly3DCollection([V[f] for f in faces], facecolor=(0.75, 0.1, 0.1, 0.12),
                            edgecolor=(0.55, 0.1, 0.1, 0.8), linewidth=0.8)
    body.set_gid("base:body")
    ax.add_collection3d(body)
    bounds.append(V)
    # Footprint on the floor, drawn stronger (the paper's sketch shows the base from above).
    foot = V[[0, 1, 3, 2, 0]]
    (line,) = ax.plot(foot[:, 0], foot[:, 1], foot[:, 2], color=(0.55, 0.1, 0.1), lw=1.2)
    line.set_gid("base:footprint")
    # Heading arrow on the deck.
    tip = ToWorld([[fp.body_center_x + fp.length / 2, 0.0, fp.height]])[0]
    mid = ToWorld([[0.0, 0.0, fp.height]])[0]
    arrow = ax.quiver(*mid, *(tip - mid), color=(0.55, 0.1, 0.1), arrow_length_ratio=0.2,
                      linewidth=1.0)
    arrow.set_gid("base:heading")
    # Wheels: the drive wheels as cylinders on the axle (their axis along the base's y, their
    # centres ± half the track from the axle's midpoint, a wheel radius above the floor), the
    # caster as a disc behind.
    if fp.wheel_radius > 0:
        for side, y in (("left", fp.wheel_track / 2), ("right", -fp.wheel_track / 2)):
            discs, tread = _CylinderFaces([0.0, y, fp.wheel_radius], fp.wheel_radius,
                                          fp.wheel_width)
            # One collection per kind of polygon: matplotlib pads polygons of different
            # lengths in one collection with unset values that can overflow its projection.
            for gid, faces, edge in ((f"base:wheel:{side}", discs, 0.6),
                                     (f"base:wheel:{side}:tread", tread, 0.2)):
                if not faces:
                    continue
                faces = [ToWorld(face) for face in faces]
                wheel = Poly3DCollection(faces, facecolor=(0.12, 0.12, 0.12, 0.45),
                                         edgecolor=(0.05, 0.05, 0.05, 0.9), linewidth=edge)
                wheel.set_gid(gid)
                ax.add_collection3d(wheel)
                bounds.append(np.vstack(faces))
    if fp.caster_radius > 0:
        t = np.linspace(0.0, 2 * math.pi, 24, endpoint=False)
        ring = ToWorld(np.column_stack([fp.caster_x + fp.caster_radius * np.cos(t),
                                        np.zeros_like(t),
                                        fp.caster_radius * (1 + np.sin(t))]))
        caster = Poly3DCollection([ring], facecolor=(0.1, 0.1, 0.1, 0.35),
                                  edgecolor=(0.1, 0.1, 0.1, 0.9), linewidth=0.6)
        caster.set_gid("base:wheel:caster")
        ax.add_collection3d(caster)
        bounds.append(ring)


def _CylinderFaces(center, radius, width, segments=32):
    """Polygons of a cylinder whose axis is the y axis through ``center`` (in the frame the
    points are given in): (the two end discs, the tread as ``segments`` quads). A width of 0
    gives one disc and no tread."""
    t = np.linspace(0.0, 2 * math.pi, segments, endpoint=False)
    cx, cy, cz = center

    def Rim(y):
        return np.column_stack([cx + radius * np.cos(t), np.full_like(t, y),
                                cz + radius * np.sin(t)])

    if width <= 0:
        return [Rim(cy)], []
    inner, outer = Rim(cy - width / 2), Rim(cy + width / 2)
    tread = [np.array([inner[i], inner[(i + 1) % segments], outer[(i + 1) % segments],
                       outer[i]]) for i in range(segments)]
    return [inner, outer], tread


def DrawKinematicSketch(
    model: MobileManipulatorModel,
    q: npt.ArrayLike,
    ax: Axes3D | None = None,
    *,
    show_frames: bool = True,
    show_joint_axes: bool = True,
    show_links: bool = True,
    show_labels: bool = True,
    base_footprint: BaseFootprint | None = BaseFootprint(),  # noqa: B008 (frozen, immutable)
    view: str = "3d",
    triad_length: float | None = None,
    axis_length: float | None = None,
    elev: float = 22.0,
    azim: float = -58.0,
    title: str | None = None,
) -> Axes3D:
    """Draws the robot's kinematic sketch at configuration q, like the paper's Figure 1.

    Everything is derived from ``model.CalcFramePoses(q)`` (X_W0 … X_Wn, X_WE) and the chain's
    joints, so the sketch is right for any q and any chain; only the base's outline comes from
    ``base_footprint`` (default: the Pioneer 3-DX's sizes, placed at the base's pose).

    Drawn (each artist carries a ``gid`` so that tests and callers can find it):

    - frames {0} … {n} and E as triads from their origins along their x (red), y (green) and
      z (blue) axes, ``triad_length`` long: Line3D with gid ``"frame:<name>:<x|y|z>"`` (name
      ``"0"`` … ``"n"``, ``"E"``); labels ``{i}`` at the origins (coincident frames share one);
    - joint axes: a prismatic joint i as an arrow along its axis for its current displacement
      d_i (``"joint:<i>:prismatic"``), a revolute joint as a dash-dotted axis line and a circle
      around it (``"joint:<i>:axis"``, ``"joint:<i>:circle"``);
    - links between consecutive frame origins (``"link:<i>"``), dashed for the base's virtual
      links (the prismatic joints along the floor), solid for the rest;
    - the base's body, footprint and wheels (``"base:…"``), on the floor from z = 0 to its height:
      each drive wheel a cylinder at ± half the track along the axle (its end discs
      ``"base:wheel:left"`` / ``"base:wheel:right"``, its tread ``"base:wheel:<side>:tread"``),
      the caster a disc (``"base:wheel:caster"``).

    The three axes have one scale (the box's sides in proportion to the data's spans) and the
    projection is orthographic, so lengths and circles are drawn true to scale.

    Args:
        model: a ``MobileManipulatorModel`` (e.g. ``PioneerCyton5Dof()``).
        q: the configuration, n finite floats.
        ax: a 3-D matplotlib Axes (``projection="3d"``) to draw into; None makes a new Figure
            (without pyplot, so no GUI backend is needed).
        show_frames, show_joint_axes, show_links, show_labels: what to draw.
        base_footprint: the base's sizes; None leaves the base out.
        view: ``"3d"`` (a perspective from ``elev``, ``azim`` in degrees) or ``"top"`` (an
            orthographic view from above, x to the right and y up).
        triad_length, axis_length: lengths (m) of the triads' axes and of the joint axes; None
            scales them to the robot (a fifth and a third of its largest link or base length).
        title: the Axes' title; None writes the model's name and q.

    Returns:
        The Axes drawn into (its Figure is ``ax.figure``).

    Raises:
        ValueError: model is not a MobileManipulatorModel, q is not n finite numbers, ax is not
            a 3-D Axes, view is unknown, or a length is not > 0.
    """
    q = _CheckModelAndQ(model, q)
    if view not in ("3d", "top"):
        raise ValueError(f"view must be '3d' or 'top'; got {view!r}")
    for name, value in (("triad_length", triad_length), ("axis_length", axis_length)):
        if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value)
                                      and value > 0):
            raise ValueError(f"{name} must be None or a finite length > 0 m; got {value!r}")
    if base_footprint is not None and not isinstance(base_footprint, BaseFootprint):
        raise ValueError(
            f"base_footprint must be a BaseFootprint or None; got {type(base_footprint).__name__}"
        )
    if ax is None:
        fig = Figure(figsize=(7.0, 6.0), layout="constrained")
        ax = fig.add_subplot(projection="3d")
    elif getattr(ax, "name", None) != "3d":
        raise ValueError(
            "ax must be a 3-D Axes (fig.add_subplot(projection='3d')); "
            f"got {type(ax).__name__} with projection {getattr(ax, 'name', None)!r}"
        )


    chain = model.chain
    n = model.num_positions()
    nb = model.base.num_positions()
    poses = model.CalcFramePoses(q)
    names = list(chain.frame_names())  # "0" … "n", "E"
    origins = [X.translation().copy() for X in poses]
    rotations = [X.rotation().matrix() for X in poses]
    axes = _JointAxes(model, poses)

    # Scale: the largest arm link, or the base's length.
    lengths = [np.linalg.norm(origins[i] - origins[i - 1]) for i in range(nb + 1, n + 2)]
    if base_footprint is not None:
        lengths.append(base_footprint.length)
    scale = max([v for v in lengths if v > 1e-9], default=0.3)
    L_triad = triad_length if triad_length is not None else 0.2 * scale
    L_axis = axis_length if axis_length is not None else 0.33 * scale

    bounds = [np.array(origins)]

    if show_links:
        for i in range(1, n + 2):
            a, b = origins[i - 1], origins[i]
            if np.linalg.norm(b - a) < 1e-9:
                continue
            virtual = i <= nb and chain.joints[i - 1].kind == PRISMATIC
            (line,) = ax.plot(*np.column_stack([a, b]),
                              color="0.55" if virtual else "0.15",
                              lw=1.0 if virtual else 3.0,
                              ls="--" if virtual else "-", solid_capstyle="round")
            line.set_gid(f"link:{names[i]}")

    if show_joint_axes:
        for i, (joint, (u, c)) in enumerate(zip(chain.joints, axes), start=1):
            symbol = "d" if joint.kind == PRISMATIC else "θ"
            if joint.kind == PRISMATIC:
                d = float(q[i - 1] + joint.d)
                length = d if abs(d) > 1e-6 else L_axis
                # Standard DH: the displacement runs from o_{i-1} along z_{i-1}; modified: it
                # ends at o_i along z_i.
                start = c if chain.convention == STANDARD else c - d * u
                vec = length * u
                arrow = ax.quiver(*start, *vec, color="tab:purple", linewidth=1.5,
                                  arrow_length_ratio=min(0.3, 0.05 / max(abs(length), 1e-9)))
                arrow.set_gid(f"joint:{i}:prismatic")
                bounds.append(np.array([start, start + vec]))
                label_at = start + 0.5 * vec
            else:
                ends = np.array([c - 0.5 * L_axis * u, c + 0.5 * L_axis * u])
                (line,) = ax.plot(*ends.T, color="tab:purple", lw=1.2, ls="-.")
                line.set_gid(f"joint:{i}:axis")
                e1, e2 = _PerpendicularBasis(u)
                t = np.linspace(0.0, 1.8 * math.pi, 40)
                r = 0.3 * L_axis
                ring = c + r * (np.outer(np.cos(t), e1) + np.outer(np.sin(t), e2))
                (circle,) = ax.plot(*ring.T, color="tab:purple", lw=1.0)
                circle.set_gid(f"joint:{i}:circle")
                # An arrowhead at the arc's end: the positive sense of rotation about u.
                tangent = -np.sin(t[-1]) * e1 + np.cos(t[-1]) * e2
                head = ax.quiver(*ring[-1], *(0.25 * r * tangent), color="tab:purple",
                                 arrow_length_ratio=1.0, linewidth=1.0)
                head.set_gid(f"joint:{i}:sense")
                bounds.append(ends)
                label_at = ends[1]
            if show_labels:
                text = ax.text(*label_at, f" {symbol}{i}", color="tab:purple", fontsize=8)
                text.set_gid(f"label:joint:{i}")

    if show_frames:
        for name, o, R in zip(names, origins, rotations):
            for k in range(3):
                tip = o + L_triad * R[:, k]
                (line,) = ax.plot(*np.column_stack([o, tip]), color=_AXIS_COLORS[k], lw=1.6)
                line.set_gid(f"frame:{name}:{_AXIS_NAMES[k]}")
                bounds.append(tip[None, :])
        if show_labels:
            # Frames that coincide (in the top view: that are above one another) share a label.
            keep = slice(0, 2) if view == "top" else slice(0, 3)
            for o, group in _GroupCoincident([p[keep] for p in origins], names):
                o = origins[names.index(group[-1])]
                label = ",".join("E" if s == "E" else f"{{{s}}}" for s in group)
                text = ax.text(*(o + 0.15 * L_triad * np.array([-1.0, -1.0, 1.0])), label,
                               fontsize=9, ha="right", va="bottom")
                text.set_gid(f"label:frame:{group[0]}")

    if base_footprint is not None:
        p_WA, heading = _BasePlanarPose(model, q, axes)
        _DrawBase(ax, p_WA, heading, base_footprint, bounds)

    # Equal scale on all three axes: the limits around everything drawn (z from the floor, or
    # lower) with a margin, and the box's sides in proportion to the limits' spans. The
    # projection is orthographic, so that the equal scale holds everywhere in the picture (a
    # perspective makes near things larger).
    pts = np.vstack(bounds)
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    lo[2] = min(float(lo[2]), 0.0)
    pad = 0.05 * max(float(np.max(hi - lo)), 1e-3)
    lo, hi = lo - pad, hi + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(lo[1], hi[1])
    ax.set_zlim(lo[2], hi[2])
    ax.set_box_aspect(tuple(hi - lo))
    ax.set_proj_type("ortho")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    if view == "top":
        ax.view_init(elev=90.0, azim=-90.0)
        ax.set_zticks([])
        ax.set_zlabel("")
    else:
        ax.view_init(elev=elev, azim=azim)
    if title is None:
        qs = ", ".join(f"{v:.3g}" for v in q)
        title = f"{model.name}: q = [{qs}]"
    ax.set_title(title, fontsize=10)
    return ax


def SaveKinematicSketch(model: MobileManipulatorModel, q: npt.ArrayLike,
                        path: str | os.PathLike[str], *, dpi: int = 150,
                        **sketch_options) -> Path:
    """Draws :func:`DrawKinematicSketch` (``sketch_options`` are its keywords) into a new Figure
    and writes it to ``path``: PNG for ``.png``, SVG for ``.svg``. Returns the path.

    Raises:
        ValueError: the suffix is neither .png nor .svg (or as DrawKinematicSketch).
    """
    path = Path(path)
    fmt = path.suffix.lower().lstrip(".")
    if fmt not in ("png", "svg"):
        raise ValueError(f"path must end in .png or .svg; got {str(path)!r}")
    ax = DrawKinematicSketch(model, q, None, **sketch_options)
    path.parent.mkdir(parents=True, exist_ok=True)
    # The same bytes for the same drawing (no date, fixed SVG ids): diagrams/ stays clean.
    return SaveFigureDeterministically(ax.figure, path, format=fmt, dpi=dpi)
