"""A mobile manipulator composed from an arm's URDF and a base's: :func:`MountArm`.

Published arms (example-robot-data's Panda, the UR arms, ...) are fixed-base descriptions; a
mobile manipulator is that arm fixed on a wheeled base. ``MountArm(arm, base, parent_link=...,
xyz=..., rpy=...)`` writes ONE URDF holding both: every element of the base's file, then every
element of the arm's, and a ``fixed`` joint from the base's ``parent_link`` to the arm's root
link at the pose X_PA = Trans(xyz) · RPY(rpy) (the arm's root frame A in the parent link's frame
P; m and rad). The file reads with :func:`~mm_drake.robots.from_urdf.FromUrdf` like any other
(its root link is the base's), and with Drake, ROS tools and Pinocchio.

Details:

- An arm whose root link is ``world`` (the UR files: a massless ``world`` link and a fixed
  ``world_joint`` to ``base_link``) loses that link: each joint from ``world`` (it must be
  fixed) hangs from ``parent_link`` instead, its origin the mounting pose times its own.
- ``prefix`` is put before every link, joint, transmission and actuator name of the arm, and
  before the references to them (``<parent>``, ``<child>``, ``<mimic>``, a transmission's
  ``<joint>``, a ``gazebo`` element's ``reference``, any ``link`` attribute); a name the base
  also uses is refused, naming it, so that no link or joint is silently shadowed.
- A material both files define with different colours or textures is renamed in the arm's
  elements (``<prefix or arm name>_<material>``); one they define alike is kept once.
- Mesh and texture filenames: ``package://`` (and ``model://``, ``file://``) URIs are kept as
  written — they resolve wherever the package is known, as they did for the source files (every
  one is resolved once when the result is read back); a relative path becomes a ``file://`` URI
  of the absolute path, since the result is written elsewhere.
- The result is read back (:func:`~mm_drake.description.read.ReadUrdfDescription`:
  one tree, every mesh resolved) before it is returned.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from pydrake.math import RigidTransform, RollPitchYaw

from mm_drake.description.merge import MountedText
from mm_drake.description.packages import ResolveUrdfPath
from mm_drake.description.read import ReadUrdfDescription
from mm_drake.validation import FiniteVector

__all__ = ["MOUNTED_FOLDER", "MountArm"]

#: The sub-folder of mm_drake's cache folder where ``MountArm(..., out=None)`` writes.
MOUNTED_FOLDER = "mounted"


def _Resolve(what: str, urdf, package_paths) -> Path:
    try:
        return ResolveUrdfPath(urdf, package_paths)
    except ValueError as err:
        raise ValueError(f"MountArm: {what}: {err}") from None


def MountArm(arm_urdf: str | os.PathLike[str], base_urdf: str | os.PathLike[str], *,
             parent_link: str, xyz: Sequence[float] = (0.0, 0.0, 0.0),
             rpy: Sequence[float] = (0.0, 0.0, 0.0), prefix: str = "",
             out: str | os.PathLike[str] | None = None, name: str | None = None,
             package_paths: Mapping[str, str | os.PathLike[str]] | None = None) -> Path:
    """Writes the URDF of an arm fixed on a base (see the module docstring) and returns its
    path.

    Args:
        arm_urdf, base_urdf: the two URDF files (paths, or ``package://`` URIs).
        parent_link: the base's link the arm is fixed to.
        xyz, rpy: the pose X_PA of the arm's root frame in that link's frame (m; rad, URDF's
            roll-pitch-yaw).
        prefix: put before every name of the arm (e.g. ``"arm_"``); needed when the two files
            share a link or joint name.
        out: the file to write (its folder is created); default: a file named by the inputs'
            hash in mm_drake's cache folder (``MM_DRAKE_CACHE_DIR``, else the user's cache
            folder), sub-folder ``mounted``.
        name: the robot's name (default ``<arm>_on_<base>``).
        package_paths: package name → folder for ``package://`` URIs of either file.

    Raises:
        ValueError: naming the file and what is wrong: a file that does not read, an unknown
            parent link (with close names), a bad pose, a name both files use, an arm whose
            ``world`` link holds a joint that is not fixed, an output that cannot be written.
    """
    arm_file = _Resolve("the arm", arm_urdf, package_paths)
    base_file = _Resolve("the base", base_urdf, package_paths)
    arm = ReadUrdfDescription(arm_file, package_paths=package_paths)
    base = ReadUrdfDescription(base_file, package_paths=package_paths)
    if not isinstance(parent_link, str) or parent_link not in base.links:
        base.CheckLink(str(parent_link))
    xyz = FiniteVector("xyz", xyz, 3, ("x", "y", "z"), owner="MountArm")
    rpy = FiniteVector("rpy", rpy, 3, ("roll", "pitch", "yaw"), owner="MountArm")
    if not isinstance(prefix, str):
        raise ValueError(f"MountArm: prefix must be a string; got {prefix!r}")
    X_PA = RigidTransform(RollPitchYaw(rpy), xyz)

    text = MountedText(arm, base, parent_link, X_PA, xyz, rpy, prefix, name)

    if out is None:
        from mm_drake.codegen.compiled import CacheFolder

        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]
        robot_name = name or f"{arm.name}_on_{base.name}"
        path = CacheFolder(MOUNTED_FOLDER) / f"{robot_name}-{digest}.urdf"
    else:
        path = Path(out).expanduser()
        if path.is_dir():
            raise ValueError(f"MountArm: out={str(out)!r} is a folder; name the URDF file")
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if not (out is None and path.is_file() and path.read_text() == text):
            # Whole or not at all (another process may be reading it: campaign workers loading
            # the same robot file): a temporary file in the folder, then renamed.
            with tempfile.NamedTemporaryFile("w", encoding="utf-8", dir=path.parent,
                                             suffix=".tmp", delete=False) as handle:
                handle.write(text)
            try:
                os.replace(handle.name, path)
            finally:
                if os.path.exists(handle.name):
                    os.unlink(handle.name)
    except OSError as err:
        raise ValueError(f"MountArm: cannot write {str(path)!r} ({err.strerror or err})") \
            from None
    ReadUrdfDescription(path, package_paths=package_paths)  # one tree, every mesh resolved
    return path.resolve()
