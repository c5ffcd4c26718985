"""The outputs of a command, checked before any work starts: a folder created and proven
writable, no file to be written in the way as a folder, an output file with the right suffix
in a writable folder; each refusal one line naming the option."""

from __future__ import annotations

import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

from mm_drake.cli.arguments import CommandError

if TYPE_CHECKING:
    from collections.abc import Iterable, Sequence


def PrepareFolder(text: str, option: str) -> Path:
    """The output folder ``text`` of ``option``, created, and proven writable by creating and
    removing a file in it."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise CommandError(f"{option} {text!r} is an existing file, not a folder; name a "
                           "folder (it is created if missing)")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise CommandError(f"{option} {text!r}: cannot create the folder "
                           f"({err.strerror or err})") from None
    try:
        with tempfile.TemporaryFile(dir=path):
            pass
    except OSError as err:
        raise CommandError(f"{option} {text!r}: cannot write into the folder "
                           f"({err.strerror or err})") from None
    return path


def CheckTargets(folder: Path, names: Iterable[str], option: str) -> None:
    """No file to be written in ``folder`` is in the way as a folder."""
    for name in names:
        if (folder / name).is_dir():
            raise CommandError(f"{option}: {str(folder / name)!r} is a folder; cannot write "
                               "the file of that name")


def PrepareFile(text: str, option: str, suffixes: Sequence[str]) -> Path:
    """The output file ``text`` of ``option``: the right suffix, its folder created and
    writable, and the file writable if it exists (opened for appending: not truncated)."""
    path = Path(text)
    if path.suffix.lower() not in suffixes:
        raise CommandError(f"{option} {text!r} must end in {' or '.join(suffixes)}")
    if path.is_dir():
        raise CommandError(f"{option} {text!r} is a folder; name a file")
    PrepareFolder(str(path.parent), f"{option}'s folder")
    if path.exists():
        try:
            with path.open("a"):
                pass
        except OSError as err:
            raise CommandError(f"{option} {text!r}: cannot write the file "
                               f"({err.strerror or err})") from None
    return path
