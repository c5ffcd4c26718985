"""How much code this process has generated: the counters :func:`GenerationCounts` reads.

- ``traces``: implementations traced (:func:`mm_drake.codegen.Trace`), one per new generated
  function; a memo hit (:func:`mm_drake.codegen.Generated`) traces nothing;
- ``sources``: Python sources new to this process, each compiled once into a code object
  (a source generated again is not compiled again: code is keyed by its source's hash);
- ``c_builds``: C modules built by the compiler (:mod:`mm_drake.codegen.compiled`);
- ``c_loads``: C modules loaded from the on-disk cache instead;
- ``c_shared``: C modules already loaded in this process that served a new function (the same
  C source: built or loaded once per process).

Each traced function that is compiled counts one of ``c_builds``, ``c_loads``, ``c_shared``.
"""

from __future__ import annotations

from collections import Counter

__all__ = ["COUNTER_NAMES", "CountGeneration", "GenerationCounts"]

#: The counters, in the order :func:`GenerationCounts` lists them.
COUNTER_NAMES = ("traces", "sources", "c_builds", "c_loads", "c_shared")

_COUNTS: Counter = Counter({name: 0 for name in COUNTER_NAMES})


def CountGeneration(name: str) -> None:
    """One more of ``name`` (one of :data:`COUNTER_NAMES`)."""
    if name not in COUNTER_NAMES:
        raise ValueError(f"no generation counter {name!r}; the counters are {COUNTER_NAMES}")
    _COUNTS[name] += 1


def GenerationCounts() -> dict[str, int]:
    """The counters of :data:`COUNTER_NAMES` since this process started (a copy): subtract two
    readings to count what a piece of work generated."""
    return {name: _COUNTS[name] for name in COUNTER_NAMES}
