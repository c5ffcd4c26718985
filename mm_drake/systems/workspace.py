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

__all__ = ["DeclareScratch", "DeclareWorkspace", "WorkspaceEntry"]


class WorkspaceEntry:
    """A system's workspace cache entry, by index: ``Eval(context)`` is the workspace in that
    context. It holds the system and the entry's index, not pydrake's ``CacheEntry`` object:
    a system that keeps its ``CacheEntry`` (which keeps the system alive from C++) is never
    garbage collected (drake 1.58); this reference is plain Python, which the collector sees."""

    __slots__ = ("_system", "_index")

    def __init__(self, system: LeafSystem_, index: CacheIndex) -> None:
        self._system = system
        self._index = index

    def Eval(self, context: Context_) -> MultibodyWorkspace:
        """The workspace of ``context`` (the system's own context)."""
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


def DeclareWorkspace(system: LeafSystem_, dynamics: ReducedDynamics) -> WorkspaceEntry:
    """Declares, on a LeafSystem, a cache entry holding a workspace of ``dynamics`` (a
    ``ReducedDynamics``: a MultibodyPlant context of its own) in each of the system's Contexts:
    the per-context scratch of the dynamics' evaluations. Returns a :class:`WorkspaceEntry`
    (``entry.Eval(context)`` is the workspace). Cloning a Context makes a fresh workspace."""
    return DeclareScratch(system, "multibody workspace", dynamics.CreateWorkspace)
