"""Visual meshes Drake's Meshcat can draw.

Drake's Meshcat draws ``.obj``, ``.gltf`` and ``.dae`` meshes only; a URDF's ``.stl`` visuals
(TIAGo's are all STL) are left out of the picture with a warning. :func:`StlToObj` writes an STL
file (binary or ASCII) as a Wavefront OBJ with the same vertices (shared corners merged) and
triangles, in a folder of this process's that is removed when the interpreter exits;
:func:`MeshcatVisualUrdf` points every ``.stl`` visual of a URDF text to such a copy. Units and
the ``scale`` attribute are unchanged (an OBJ, like an STL, has no units).
"""

from __future__ import annotations

import atexit
import hashlib
import re
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from mm_drake.description.edit import WithVisualMeshes

if TYPE_CHECKING:
    import os

__all__ = ["MeshcatVisualUrdf", "ReadStl", "StlToObj"]

_FOLDER: Path | None = None
_CONVERTED: dict[tuple, Path] = {}

_FLOAT = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_VERTEX = re.compile(rb"vertex\s+(" + _FLOAT.encode() + rb")\s+(" + _FLOAT.encode() + rb")\s+("
                     + _FLOAT.encode() + rb")")


def ReadStl(path: str | os.PathLike[str]) -> tuple[np.ndarray, np.ndarray]:
    """(vertices (N x 3), triangles (M x 3 vertex indices, 0-based)) of an STL file, binary or
    ASCII, with coincident corners merged. Raises ValueError naming the file if it holds no
    triangle or is neither format."""
    path = Path(path)
    data = path.read_bytes()
    corners = None
    if len(data) >= 84:
        count = int.from_bytes(data[80:84], "little")
        if len(data) == 84 + 50 * count:
            records = np.frombuffer(data, dtype=np.dtype([("normal", "<f4", 3),
                                                          ("corners", "<f4", (3, 3)),
                                                          ("attribute", "<u2")]),
                                    count=count, offset=84)
            corners = records["corners"].reshape(-1, 3).astype(np.float64)
    if corners is None:
        if not data.lstrip().startswith(b"solid"):
            raise ValueError(f"{path} is neither a binary STL (its size does not match its "
                             "triangle count) nor an ASCII one (it does not start with 'solid')")
        corners = np.array(_VERTEX.findall(data), dtype=np.float64).reshape(-1, 3)
        if corners.shape[0] % 3:
            raise ValueError(f"{path}: an ASCII STL has three vertices per facet; found "
                             f"{corners.shape[0]} vertices")
    if corners.shape[0] == 0:
        raise ValueError(f"{path} holds no triangle")
    if not np.all(np.isfinite(corners)):
        raise ValueError(f"{path} has vertices that are not finite numbers")
    vertices, index = np.unique(corners, axis=0, return_inverse=True)
    return vertices, index.reshape(-1, 3)


def _Folder() -> Path:
    global _FOLDER
    if _FOLDER is None:
        _FOLDER = Path(tempfile.mkdtemp(prefix="mm_drake_meshes_"))
        atexit.register(shutil.rmtree, _FOLDER, True)
    return _FOLDER


def StlToObj(path: str | os.PathLike[str]) -> Path:
    """The STL file ``path`` as an OBJ file (converted once per process and file version)."""
    path = Path(path).resolve()
    stat = path.stat()
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    if key in _CONVERTED and _CONVERTED[key].is_file():
        return _CONVERTED[key]
    vertices, triangles = ReadStl(path)
    digest = hashlib.sha256(repr(key).encode()).hexdigest()[:16]
    out = _Folder() / f"{path.stem}_{digest}.obj"
    lines = [f"# {path.name}, converted from STL by mm_drake"]
    lines += [f"v {x!r} {y!r} {z!r}" for x, y, z in vertices.tolist()]
    lines += [f"f {a} {b} {c}" for a, b, c in (triangles + 1).tolist()]
    out.write_text("\n".join(lines) + "\n")
    _CONVERTED[key] = out
    return out


def MeshcatVisualUrdf(text: str) -> str:
    """URDF text whose ``.stl`` visual meshes (given as ``file://`` URIs or absolute paths, as
    in ``WeldedUrdfString``'s output) point to OBJ copies (:func:`StlToObj`)."""

    def Obj(filename):
        if not filename.lower().endswith(".stl"):
            return None
        local = filename[len("file://"):] if filename.startswith("file://") else filename
        if not Path(local).is_absolute():
            return None
        return "file://" + str(StlToObj(local))

    return WithVisualMeshes(text, Obj)
