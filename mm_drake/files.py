"""Reading and writing the small data files of mm_drake (robot files, scenarios, campaigns):
TOML (``.toml``) or YAML (``.yaml``/``.yml``), chosen by the file's ending; one reader and one
vocabulary for the errors about their fields, whichever kind of file it is.

- :func:`ReadDataFile` returns the file's top-level mapping; every error names the file;
  :meth:`DataFile.Read` adds the file's name for the errors about its fields and its folder.
- :func:`WriteDataFile` writes plain data (strings, numbers, booleans, None, lists/tuples and
  dicts of them) so that :func:`ReadDataFile` gives the same values back: floats are written
  with ``repr`` (the shortest text that reads back to the same double).
- :func:`TypeName` says what a value read from a file is, in the files' words ("a string",
  "a table"); :func:`UnknownField` and :func:`WrongField` are the errors about a field, naming
  the file, the field, what was found and what is expected.

TOML has no null: None is written as the string ``"none"`` and the readers of scenario and
campaign files accept ``"none"`` (and YAML's ``null``) for their optional fields. YAML 1.1, as
PyYAML reads it, takes ``1e-6`` (an exponent without a decimal point) for a string; readers of
numbers accept such strings (:func:`IsNumber`, :func:`AsNumber`).

The JSON files mm_drake writes (``summary.json``, ``verification.json``, a campaign's
``campaign.json``, ``runs.jsonl`` and ``report.json``, the limit report in ``simulation.npz``)
are strict JSON, which every parser reads: :func:`JsonReady` makes the data, :func:`JsonText`
the text (``allow_nan=False``), :func:`WriteJsonFile` the file. JSON has no NaN or infinity,
so **a number that is not finite is written as null**; a reader finds null where the value was
NaN (not computed, or undefined: e.g. the largest error of a check that did not run) or ±inf
(unbounded: e.g. the margin to limits a robot does not have, or a condition number at an exact
singularity); a field that may also be None in Python (e.g. a run's ``settling_time``) says in
its documentation what None means there.

Output files: :func:`OutputPath` (and :func:`WriteTextFile`, :func:`OutputFolder`) check a path
before anything is written, and turn what the operating system refuses into a ``ValueError``
naming the path: a folder given for a file, a file given for a folder, a parent that is a file,
a folder that cannot be created or written to. A missing parent folder is created.
"""

from __future__ import annotations

import difflib
import json
import math
import numbers
import os
import re
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # Python 3.10: the same parser, from PyPI (a dependency there).
    import tomli as tomllib

__all__ = ["AsNumber", "DATA_FILE_SUFFIXES", "DataFile", "IsNumber", "JsonReady", "JsonText",
           "NONE_TEXT", "OutputFolder", "OutputPath", "ReadDataFile", "TypeName", "UnknownField",
           "WriteDataFile", "WriteJsonFile", "WriteTextFile", "WrongField"]

#: The endings of data files.
DATA_FILE_SUFFIXES = (".toml", ".yaml", ".yml")
#: How None is written in a TOML file (which has no null).
NONE_TEXT = "none"

# A number in exponent notation without a decimal point ("1e-6"), which YAML 1.1 reads as a
# string.
_EXPONENT_NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)[eE][-+]?\d+$")


def TypeName(value: object) -> str:
    """What a value read from a file is, in the files' words."""
    return {bool: "a boolean", str: "a string", int: "an integer", float: "a number",
            list: "an array", tuple: "an array", dict: "a table",
            type(None): "null"}.get(type(value), type(value).__name__)


def IsNumber(value: object) -> bool:
    """A real number (not a boolean), or a string YAML 1.1 left unread such as ``"1e-6"``."""
    if isinstance(value, str):
        return bool(_EXPONENT_NUMBER.match(value.strip()))
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def AsNumber(value: str | float) -> float:
    """The number :func:`IsNumber` accepts (ints stay ints)."""
    return float(value) if isinstance(value, str) else value


def UnknownField(where: str, name: object, known: Iterable[str], prefix: str = "") -> ValueError:
    """The error for the field ``name`` (``prefix`` + name, e.g. ``"criteria."``) that is not
    one of ``known``, in a file ``where`` names: with the close names, and all of them."""
    known = list(known)
    close = difflib.get_close_matches(str(name), known, n=3)
    hint = f"did you mean {[prefix + c for c in close]}? " if close else ""
    return ValueError(f"{where}: unknown field {prefix + str(name)!r}; {hint}known fields: "
                      f"{[prefix + k for k in known]}")


def WrongField(where: str, name: str, expected: str, value: object) -> ValueError:
    """The error for the field ``name`` whose ``value`` is not ``expected`` (e.g. ``"a
    string"``), in a file ``where`` names: the value and what it is."""
    return ValueError(f"{where}: field {name!r} must be {expected}; got {value!r} "
                      f"({TypeName(value)})")


def ReadDataFile(path: str | os.PathLike[str], what: str) -> dict[str, Any]:
    """The top-level mapping of the TOML or YAML file ``path``; ``what`` names the kind of file
    in errors (e.g. ``"scenario file"``).

    Raises:
        ValueError: the file does not exist, has another ending, is not valid TOML/YAML, or is
            not a mapping at the top (the message names the file).
    """
    file = Path(path).expanduser()
    if file.is_dir():
        raise ValueError(f"{what} {str(path)!r} is a folder; expected a TOML or YAML file")
    if not file.is_file():
        raise ValueError(f"{what} {str(path)!r} does not exist")
    suffix = file.suffix.lower()
    if suffix == ".toml":
        try:
            with file.open("rb") as f:
                return tomllib.load(f)
        except tomllib.TOMLDecodeError as err:
            raise ValueError(f"{what} {file}: not valid TOML: {err}") from None
        except UnicodeDecodeError as err:
            raise ValueError(f"{what} {file}: not valid TOML: {err}") from None
    if suffix in (".yaml", ".yml"):
        import yaml  # PyYAML, which Drake's YAML reader uses
        from pydrake.common.yaml import yaml_load_file

        try:
            data = yaml_load_file(str(file))
        except (RuntimeError, yaml.YAMLError, UnicodeDecodeError) as err:
            raise ValueError(f"{what} {file}: not valid YAML: {_OneLine(err)}") from None
        if data is None:
            return {}
        if not isinstance(data, dict):
            raise ValueError(f"{what} {file}: expected a mapping of fields at the top; got "
                             f"{TypeName(data)}")
        return data
    raise ValueError(f"{what} {file}: unknown format {suffix!r}; expected .toml, .yaml or .yml")


@dataclass(frozen=True)
class DataFile:
    """A data file's top-level mapping (``data``), with ``where``, ``"<what> <its resolved
    path>"``, the prefix of the errors about its fields, and ``folder``, the folder that holds
    it, where the file names it gives are looked for."""

    data: dict[str, Any]
    where: str
    folder: Path

    @classmethod
    def Read(cls, path: str | os.PathLike[str], what: str) -> DataFile:
        """:func:`ReadDataFile` of ``path`` (``~`` expanded), with its ``where`` and
        ``folder``.

        Raises:
            ValueError: as :func:`ReadDataFile`.
        """
        file = Path(path).expanduser()
        data = ReadDataFile(file, what)
        file = file.resolve()
        return cls(data, f"{what} {file}", file.parent)


def JsonReady(value: object) -> object:
    """``value`` as strict JSON data, recursively: mappings with string keys, tuples and numpy
    arrays as lists, numpy scalars as Python numbers, paths as strings, and every number that
    is not finite (NaN, ±inf) as None (JSON's null: see the module docstring); anything else
    as it is."""
    if isinstance(value, dict):
        return {str(k): JsonReady(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [JsonReady(v) for v in value]
    if isinstance(value, np.ndarray):
        return JsonReady(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value


def JsonText(value: object, *, indent: int | None = None, sort_keys: bool = False,
             separators: tuple[str, str] | None = None) -> str:
    """Strict JSON text of ``value`` (:func:`JsonReady` first: no NaN or Infinity, which
    strict parsers refuse; ``json.dumps``'s formatting arguments)."""
    return json.dumps(JsonReady(value), allow_nan=False, indent=indent, sort_keys=sort_keys,
                      separators=separators)


def WriteJsonFile(path: str | os.PathLike[str], value: object, what: str,
                  indent: int | None = 2) -> Path:
    """Writes ``value`` as strict JSON (:func:`JsonText`, one trailing newline) to ``path``
    (:func:`WriteTextFile`); ``what`` names the file in errors. Returns the path."""
    return WriteTextFile(path, JsonText(value, indent=indent) + "\n", what)


# ---- output paths ----------------------------------------------------------------------------

def _Reason(err: OSError) -> str:
    return err.strerror or type(err).__name__


def OutputPath(path: str | os.PathLike[str], what: str) -> Path:
    """``path`` (``~`` expanded) ready to be written as a file: its folder created where
    missing. ``what`` names the file in errors (e.g. ``"CSV file"``).

    Raises:
        ValueError: naming the path: it is a folder; a folder on the way is a file; its
            folder cannot be created or is not writable; the file exists and is not
            writable.
    """
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path):
        raise ValueError(f"{what}: expected a file name (a non-empty string or path); got "
                         f"{path!r}")
    file = Path(path).expanduser()
    if file.is_dir():
        raise ValueError(f"{what} {file} is a folder; expected a file name in it (e.g. "
                         f"{file / ('name' + (file.suffix or ''))})")
    folder = file.parent
    for ancestor in (folder, *folder.parents):
        if ancestor.exists() or ancestor.is_symlink():
            if not ancestor.is_dir():
                raise ValueError(f"{what} {file}: {ancestor} is a file, not a folder")
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"{what} {file}: cannot create its folder {folder}: "
                         f"{_Reason(err)}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {file}: the folder {folder} is not writable")
    if file.exists() and not os.access(file, os.W_OK):
        raise ValueError(f"{what} {file} exists and is not writable")
    return file


def OutputFolder(path: str | os.PathLike[str], what: str) -> Path:
    """The folder ``path`` (``~`` expanded), created with its parents where missing, ready for
    files to be written in it; ``what`` names it in errors (e.g. ``"results folder"``).

    Raises:
        ValueError: naming the path: it (or a folder on the way) is a file, or it cannot be
            created or written to.
    """
    if not isinstance(path, (str, os.PathLike)) or not os.fspath(path):
        raise ValueError(f"{what}: expected a folder name (a non-empty string or path); got "
                         f"{path!r}")
    folder = Path(path).expanduser()
    for ancestor in (folder, *folder.parents):
        if ancestor.exists() or ancestor.is_symlink():
            if not ancestor.is_dir():
                where = "is a file" if ancestor == folder else f"is inside the file {ancestor}"
                raise ValueError(f"{what} {folder} {where}, not a folder")
            break
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise ValueError(f"{what} {folder}: cannot create it: {_Reason(err)}") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ValueError(f"{what} {folder} is not writable")
    return folder


def WriteTextFile(path: str | os.PathLike[str], text: str, what: str) -> Path:
    """Writes ``text`` to ``path`` (UTF-8; checked first by :func:`OutputPath`); returns the
    path.

    Raises:
        ValueError: as :func:`OutputPath`, or the write itself failed (naming the path and the
            reason, e.g. a read-only file system or a full disk).
    """
    file = OutputPath(path, what)
    try:
        file.write_text(text, encoding="utf-8")
    except OSError as err:
        raise ValueError(f"{what} {file}: cannot be written: {_Reason(err)}") from None
    return file


def _OneLine(message) -> str:
    return " ".join(str(message).split())


def _Plain(value, where):
    """``value`` as TOML/YAML-ready plain data (tuples as lists, numpy scalars as numbers)."""
    if isinstance(value, dict):
        return {str(k): _Plain(v, f"{where}.{k}") for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_Plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if hasattr(value, "tolist") and not isinstance(value, (str, bytes)):
        return _Plain(value.tolist(), where)
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, numbers.Integral):
        return int(value)
    if isinstance(value, numbers.Real):
        x = float(value)
        if not math.isfinite(x):
            raise ValueError(f"{where}: cannot write the non-finite number {x!r}")
        return x
    raise ValueError(f"{where}: cannot write {type(value).__name__} {value!r} to a data file")


def _TomlValue(value) -> str:
    if value is None:
        return json.dumps(NONE_TEXT)
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # JSON's escapes are TOML basic-string escapes
    if isinstance(value, list):
        return "[" + ", ".join(_TomlValue(v) for v in value) + "]"
    return "{" + ", ".join(f"{_TomlKey(k)} = {_TomlValue(v)}" for k, v in value.items()) + "}"


def _TomlKey(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def _TomlTable(data: dict, prefix: str, lines: list):
    tables = []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        else:
            lines.append(f"{_TomlKey(key)} = {_TomlValue(value)}")
    for key, value in tables:
        name = f"{prefix}.{_TomlKey(key)}" if prefix else _TomlKey(key)
        lines.append("")
        lines.append(f"[{name}]")
        _TomlTable(value, name, lines)


def WriteDataFile(path: str | os.PathLike[str], data: dict[str, Any], what: str,
                  header: str = "") -> Path:
    """Writes ``data`` (a mapping of plain values) as TOML or YAML, by ``path``'s ending, with
    ``header`` as comment lines at the top; returns the path.

    Raises:
        ValueError: another ending, a value that is not plain data (or not finite), or a path
            that cannot be written (:func:`OutputPath`).
    """
    file = Path(path).expanduser()
    suffix = file.suffix.lower()
    if suffix not in DATA_FILE_SUFFIXES:
        raise ValueError(f"{what} {file}: unknown format {suffix!r}; expected .toml, .yaml or "
                         ".yml")
    plain = _Plain(dict(data), what)
    comments = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines())
    if suffix == ".toml":
        lines = []
        _TomlTable(plain, "", lines)
        text = "\n".join(lines) + "\n"
    else:
        import yaml

        text = yaml.safe_dump(plain, sort_keys=False, default_flow_style=None, width=100)
    return WriteTextFile(file, comments + text, what)
