"""Drake diagrams drawn with Graphviz: a ``Diagram`` as a ``.dot`` file and, when Graphviz's
``dot`` is installed, an ``.svg`` (:func:`DiagramToGraphviz`), with Drake's run-dependent ids
made stable (:func:`NormalizeGraphvizIds`).
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:

    from pydrake.systems.framework import System


__all__ = [
    "DiagramToGraphviz",
    "GraphvizFiles",
    "NormalizeGraphvizIds",
]


@dataclass(frozen=True)
class GraphvizFiles:
    """What :func:`DiagramToGraphviz` wrote: the .dot file, the .svg file or None, and, when no
    svg was written, why (``svg_skipped_reason``)."""

    dot_path: Path
    svg_path: Path | None
    svg_skipped_reason: str | None = None


_GRAPHVIZ_ID = re.compile(r"(?<![A-Za-z0-9])(_|cluster|s)(\d+)(?=[A-Za-z:\s\[{;]|$)")


def NormalizeGraphvizIds(dot: str) -> str:
    """Renumbers the system ids in a ``GetGraphvizString`` text (``_17``, ``cluster17…``,
    ``s3``) in order of first appearance. Drake's ids count every system made in the process,
    so without this the text of one diagram depends on what was built before it; with it, the
    text is a function of the diagram alone (used to detect a stale committed diagram). Edge
    lines, whose order Drake does not fix, are sorted."""
    numbers: dict[str, str] = {}

    def Sub(match):
        prefix, number = match.group(1), match.group(2)
        new = numbers.setdefault(number, str(len(numbers)))
        return prefix + new

    lines = _GRAPHVIZ_ID.sub(Sub, dot).split("\n")
    # Drake writes the edges in an order that varies from run to run: sort each run of edge
    # lines (their order has no meaning in Graphviz).
    out, edges = [], []
    for line in lines:
        if " -> " in line:
            edges.append(line)
            continue
        out += sorted(edges)
        edges = []
        out.append(line)
    out += sorted(edges)
    return "\n".join(out)


def DiagramToGraphviz(diagram: System, dot_path: str | os.PathLike[str],
                      svg_path: str | os.PathLike[str] | None = None, *,
                      max_depth: int | None = None,
                      timeout: float = 120.0) -> GraphvizFiles:
    """Writes ``diagram.GetGraphvizString(max_depth=max_depth)`` (ids normalized by
    :func:`NormalizeGraphvizIds`) to ``dot_path`` and, if
    Graphviz's ``dot`` is on PATH, renders it to ``svg_path`` (default: ``dot_path`` with the
    suffix .svg).

    Args:
        diagram: a Drake System (usually a Diagram).
        max_depth: how many levels of nested diagrams to draw (None: all; 0: one block).
        timeout: seconds ``dot`` may take.

    Returns:
        A :class:`GraphvizFiles`. When ``dot`` is missing, its ``svg_path`` is None, its
        ``svg_skipped_reason`` says so, and a UserWarning is issued.

    Raises:
        ValueError: diagram has no GetGraphvizString, or max_depth is not None or an int >= 0.
        RuntimeError: ``dot`` failed (its exit code and stderr are in the message) or timed out.
    """
    if not hasattr(diagram, "GetGraphvizString"):
        raise ValueError(f"diagram must be a Drake System or Diagram; got {type(diagram).__name__}")
    if max_depth is not None and (isinstance(max_depth, bool) or not isinstance(max_depth, int)
                                  or max_depth < 0):
        raise ValueError(f"max_depth must be None or an integer >= 0; got {max_depth!r}")
    dot_path = Path(dot_path)
    svg_path = Path(svg_path) if svg_path is not None else dot_path.with_suffix(".svg")
    dot_path.parent.mkdir(parents=True, exist_ok=True)
    dot_path.write_text(NormalizeGraphvizIds(diagram.GetGraphvizString(max_depth=max_depth)),
                        encoding="utf-8")
    dot = shutil.which("dot")
    if dot is None:
        reason = ("svg not written: Graphviz's 'dot' was not found on PATH (install Graphviz, "
                  "e.g. apt-get install graphviz); the .dot file was written")
        warnings.warn(f"DiagramToGraphviz: {reason}: {dot_path}", UserWarning, stacklevel=2)
        return GraphvizFiles(dot_path, None, reason)
    svg_path.parent.mkdir(parents=True, exist_ok=True)
    try:
        result = subprocess.run([dot, "-Tsvg", str(dot_path), "-o", str(svg_path)],
                                capture_output=True, text=True, timeout=timeout, check=False)
    except subprocess.TimeoutExpired as err:
        raise RuntimeError(f"Graphviz 'dot' took more than {timeout} s on {dot_path}") from err
    if result.returncode != 0:
        raise RuntimeError(
            f"Graphviz 'dot' failed (exit code {result.returncode}) rendering {dot_path} to "
            f"{svg_path}: {result.stderr.strip()}"
        )
    return GraphvizFiles(dot_path, svg_path, None)
