"""A system's vectors read and written the same way for every scalar type: a port calls one
function whatever its system's scalar type, and the type chooses, once, how values cross
between Drake's vectors and the lists of scalars the equations take.

- floats: a vector is read through a view of its storage (``BasicVector.value()``, no copy
  before ``tolist``), one sum finds any NaN or inf (``inf − inf`` is NaN too), and an output is
  written from a float array (drake >= 1.58 converts a tuple or list three times slower);
- AutoDiffXd and symbolic ``Expression``: a vector is copied (object arrays have no views),
  a float an equation returned (a constant) is promoted to the type before it is written, and
  finiteness is checked on the values (AutoDiffXd) or not at all (an expression has none).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from pydrake.autodiffutils import AutoDiffXd
from pydrake.symbolic import Expression

if TYPE_CHECKING:
    from collections.abc import Sequence

    from pydrake.systems.framework import VectorBase_

__all__ = ["ScalarVectors", "VectorsOf"]


class ScalarVectors:
    """How one scalar type's vectors are read, checked and written (see the module docstring);
    :func:`VectorsOf` gives the one of each type.

    Attributes:
        scalar_type: float, AutoDiffXd or Expression.
    """

    scalar_type: type

    def Values(self, vector: VectorBase_) -> list:
        """A Drake ``BasicVector``'s (or ``VectorBase``'s) entries as a list of scalars."""
        return list(vector.CopyToVector())

    def Finite(self, values: Sequence) -> bool:
        """Whether every entry's value is finite (True for expressions, which have none)."""
        return True

    def Array(self, values: Sequence) -> np.ndarray:
        """``values`` as the array an output or a derivative is set from."""
        cls = self.scalar_type
        return np.array([v if isinstance(v, cls) else cls(float(v)) for v in values],
                        dtype=object)


class _FloatVectors(ScalarVectors):
    scalar_type = float

    def Values(self, vector: VectorBase_) -> list:
        return vector.value().tolist()

    def Finite(self, values: Sequence) -> bool:
        return math.isfinite(sum(values))

    def Array(self, values: Sequence) -> np.ndarray:
        return np.array(values)


class _AutoDiffVectors(ScalarVectors):
    scalar_type = AutoDiffXd

    def Finite(self, values: Sequence) -> bool:
        return math.isfinite(sum(v.value() if isinstance(v, AutoDiffXd) else v for v in values))


class _SymbolicVectors(ScalarVectors):
    scalar_type = Expression


_VECTORS = {cls.scalar_type: cls() for cls in (_FloatVectors, _AutoDiffVectors, _SymbolicVectors)}


def VectorsOf(scalar_type: type) -> ScalarVectors:
    """The :class:`ScalarVectors` of ``scalar_type`` (float, AutoDiffXd or Expression)."""
    return _VECTORS[scalar_type]
