"""Per-context scratch: a system's multibody workspace lives in its Drake Context."""

from __future__ import annotations

from typing import TYPE_CHECKING

from pydrake.common.value import AbstractValue
from pydrake.systems.framework import ValueProducer

if TYPE_CHECKING:
    from collections.abc import Callable

    from pydrake.systems.framework import CacheIndex, Context_, LeafSystem_

    from mm_drake.dynamics.multibody import MultibodyWorkspace
    from mm_drake.dynamics.reduced import ReducedDynamics

__all__ = ["DeclareCached", "DeclareScratch", "DeclareWorkspace", "WorkspaceEntry"]


class WorkspaceEntry:
    """A system's cache entry (a workspace, scratch or a cached value), by index:
    ``Eval(context)`` is its value in that context. It holds the system and the entry's index,
    not pydrake's ``CacheEntry`` object: a system that keeps its ``CacheEntry`` (which keeps
    the system alive from C++) is never garbage collected (drake 1.58); this reference is plain
    Python, which the collector sees."""

    __slots__ = ("_system", "_index")

    def __init__(self, system: LeafSystem_, index: CacheIndex) -> None:
        self._system = system
        self._index = index

    def Eval(self, context: Context_) -> MultibodyWorkspace:
        """The value in ``context`` (the system's own context)."""
        return self._system.get_cache_entry(self._index).Eval(context)


def DeclareScratch(system: LeafSystem_, description: str,
                   create: Callable[[], object]) -> WorkspaceEntry:
    """Declares, on a LeafSystem, a cache entry holding ``create()`` in each of the system's
    Contexts (scratch that no evaluation in another Context may see, e.g. a solver's warm
    start). The value must make a fresh one when copied (Drake copies it when it clones a
    Context). Returns a :class:`WorkspaceEntry`."""
    def Allocate():
        return AbstractValue.Make(create())

    def Calc(context, value):
        pass  # Nothing to compute: the value is scratch, allocated per context.

    entry = system.DeclareCacheEntry(
        description=description,
        value_producer=ValueProducer(allocate=Allocate, calc=Calc),
        prerequisites_of_calc={system.nothing_ticket()})
    return WorkspaceEntry(system, entry.cache_index())


def DeclareCached(system: LeafSystem_, description: str,
                  calc: Callable[[Context_, AbstractValue], None],
                  prerequisites: set) -> WorkspaceEntry:
    """Declares, on a LeafSystem, a cache entry holding a Python value that
    ``calc(context, value)`` computes (``value.set_value(...)``) and Drake recomputes only when
    one of ``prerequisites`` (tickets) changes: one evaluation that several outputs read.
    Returns a :class:`WorkspaceEntry` (``entry.Eval(context)`` is the value)."""
    entry = system.DeclareCacheEntry(
        description=description,
        value_producer=ValueProducer(allocate=lambda: AbstractValue.Make(()), calc=calc),
        prerequisites_of_calc=prerequisites)
    return WorkspaceEntry(system, entry.cache_index())


def DeclareWorkspace(system: LeafSystem_, dynamics: ReducedDynamics) -> WorkspaceEntry:
    """Declares, on a LeafSystem, a cache entry holding a workspace of ``dynamics`` (a
    ``ReducedDynamics``: a MultibodyPlant context of its own) in each of the system's Contexts:
    the per-context scratch of the dynamics' evaluations. Returns a :class:`WorkspaceEntry`
    (``entry.Eval(context)`` is the workspace). Cloning a Context makes a fresh workspace."""
    return DeclareScratch(system, "multibody workspace", dynamics.CreateWorkspace)
