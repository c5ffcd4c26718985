"""Where the files a URDF names are: Drake's ``PackageMap`` with the packages a description may
use, ``package://`` (and ``model://``) URIs resolved through it, and every mesh or texture
filename made an absolute path.

- ``MakePackageMap(package_paths)`` is the map used: Drake's own packages, the ``package_paths``
  given (name → folder), the ROS_PACKAGE_PATH environment variable, and the packages that
  installed software registers in an ament resource index (``share/ament_index/
  resource_index/packages/<name>``, the package then at ``share/<name>``) under the prefixes of
  AMENT_PREFIX_PATH, under ``sys.prefix`` and under every ``cmeel.prefix`` folder on
  ``sys.path`` (where wheels built with cmeel install, e.g. the PyPI package
  ``example-robot-data``), and last ``mm_drake`` itself (the installed package's folder, unless
  a package of that name is found first), so that ``package://mm_drake/robots/pmb2_base.urdf``
  names a description shipped here.

  Example: the PyPI package ``example-robot-data`` (5.x, 6.x) installs its robots under
  ``site-packages/cmeel.prefix/share/example-robot-data/robots`` and registers the ament
  package ``example-robot-data`` there; its URDFs name their meshes
  ``package://example-robot-data/robots/...``. Its ``package.xml`` calls the package
  ``example_robot_descriptions``, so a crawl for ``package.xml`` files
  (``PackageMap.PopulateFromFolder`` / ``PopulateFromEnvironment``) would register the wrong
  name: the ament index is what resolves it. Give the same map to a Drake ``Parser`` with
  ``parser.package_map().AddMap(MakePackageMap())``.
- ``ResolveUrdfPath`` and ``ResolvePackageUri``: the file a URDF argument or a URI names.
- ``Resolver``: a description's filenames to absolute paths (relative names against the URDF's
  folder, ``file://`` URIs, ``package://name/...`` through the map), recording the packages
  used, so that a description's text can be rewritten with absolute ``file://`` URIs
  (``FileUri``) for Drake's ``Parser.AddModelsFromString``.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Mapping
from pathlib import Path

from pydrake.multibody.parsing import PackageMap

__all__ = [
    "MM_DRAKE_PACKAGE",
    "FileUri",
    "MakePackageMap",
    "ResolvePackageUri",
    "ResolveUrdfPath",
    "Resolver",
]

#: The package name of mm_drake's own files (``package://mm_drake/robots/pmb2_base.urdf``).
MM_DRAKE_PACKAGE = "mm_drake"


def _AmentPrefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    prefixes.append(Path(sys.prefix))
    for entry in sys.path:
        if entry:
            prefixes.append(Path(entry) / "cmeel.prefix")
    out, seen = [], set()
    for p in prefixes:
        key = str(p)
        if key not in seen and (p / "share" / "ament_index").is_dir():
            seen.add(key)
            out.append(p)
    return out


def MakePackageMap(package_paths: Mapping[str, str | os.PathLike[str]] | None = None) -> PackageMap:
    """Drake's PackageMap with the packages URDF files may name (see the module docstring).

    ``package_paths`` (name → folder) come first and win over what the environment provides.
    Raises ValueError for a folder that does not exist or a name Drake already maps elsewhere.
    """
    package_map = PackageMap()
    for name, folder in (package_paths or {}).items():
        if not isinstance(name, str) or not name:
            raise ValueError(f"package names must be non-empty strings; got {name!r}")
        folder_path = Path(folder).expanduser()
        if not folder_path.is_dir():
            raise ValueError(f"the folder {str(folder)!r} given for package {name!r} does not "
                             "exist")
        try:
            package_map.Add(name, str(folder_path.resolve()))
        except RuntimeError as err:
            raise ValueError(f"package {name!r} cannot be mapped to {str(folder)!r}: {err}") \
                from None
    if os.environ.get("ROS_PACKAGE_PATH"):
        package_map.PopulateFromRosPackagePath()
    for prefix in _AmentPrefixes():
        index = prefix / "share" / "ament_index" / "resource_index" / "packages"
        if not index.is_dir():
            continue
        for marker in sorted(index.iterdir()):
            folder = prefix / "share" / marker.name
            if folder.is_dir() and not package_map.Contains(marker.name):
                package_map.Add(marker.name, str(folder))
    if not package_map.Contains(MM_DRAKE_PACKAGE):
        package_map.Add(MM_DRAKE_PACKAGE, str(Path(__file__).resolve().parents[1]))
    return package_map


def ResolveUrdfPath(path: str | os.PathLike[str],
                    package_paths: Mapping[str, str | os.PathLike[str]] | None = None) -> Path:
    """The file a URDF argument names: a path (``~`` expanded), or a ``package://`` (or
    ``model://``) URI resolved by :func:`ResolvePackageUri`. Raises ValueError for anything
    else."""
    if isinstance(path, (str, os.PathLike)):
        text = os.fspath(path)
        if text.startswith(("package://", "model://")):
            return Path(ResolvePackageUri(text, package_paths))
        return Path(text).expanduser()
    raise ValueError(f"the URDF must be a file path or a package:// URI; got {path!r}")


def ResolvePackageUri(uri: str, package_paths: Mapping[str, str | os.PathLike[str]] | None = None,
                      package_map: PackageMap | None = None) -> str:
    """The absolute path of a ``package://name/relative/path`` (or ``model://``) URI.

    Raises ValueError naming the package if the map does not know it."""
    package_map = package_map or MakePackageMap(package_paths)
    name, rest = _SplitPackageUri(uri)
    if not package_map.Contains(name):
        raise ValueError(f"cannot resolve {uri!r}: unknown package {name!r}; "
                         f"{_PackageHelp(package_map)}")
    return str(Path(package_map.GetPath(name)) / rest)


def _SplitPackageUri(uri: str) -> tuple[str, str]:
    scheme, rest = uri.split("://", 1)
    if scheme not in ("package", "model"):
        raise ValueError(f"{uri!r} is not a package:// URI")
    name, _, relative = rest.partition("/")
    if not name:
        raise ValueError(f"{uri!r} names no package")
    return name, relative


def _PackageHelp(package_map: PackageMap) -> str:
    known = sorted(package_map.GetPackageNames())
    return (f"known packages: {known}; pass package_paths={{name: folder}} or install the "
            "package that provides it")


class Resolver:
    """Mesh filenames to absolute paths, recording the packages used."""

    def __init__(self, base_directory: Path, package_map: PackageMap, where: str) -> None:
        self.base = base_directory
        self.package_map = package_map
        self.where = where
        self.packages = {}

    @classmethod
    def FromPackages(cls, base_directory: Path, packages: Mapping[str, str],
                     where: str) -> Resolver:
        """A resolver with exactly ``packages`` (name → folder), e.g. those a description used."""
        package_map = PackageMap.MakeEmpty()
        for name, folder in packages.items():
            package_map.Add(name, folder)
        return cls(base_directory, package_map, where)

    def __call__(self, filename: str, at: str) -> str:
        """The absolute path of ``filename``; errors name ``at`` (file and line)."""
        if "://" in filename:
            scheme = filename.split("://", 1)[0]
            if scheme in ("package", "model"):
                name, rest = _SplitPackageUri(filename)
                if name not in self.packages:
                    if not self.package_map.Contains(name):
                        raise ValueError(
                            f"{at}: cannot resolve {filename!r}: unknown package {name!r} "
                            f"(file {self.where}); {_PackageHelp(self.package_map)}")
                    self.packages[name] = self.package_map.GetPath(name)
                return str(Path(self.packages[name]) / rest)
            if scheme == "file":
                return str(Path(filename[len("file://"):]))
            raise ValueError(f"{at}: cannot resolve {filename!r}: only package://, model://, "
                             "file:// URIs and file paths are supported")
        path = Path(filename)
        return str(path if path.is_absolute() else (self.base / path).resolve())


def FileUri(path: str) -> str:
    """``file://`` and an absolute path: what Drake's parser reads in a URDF string."""
    return "file://" + path
