"""Support for the notebooks in ``notebooks/``: the one switch that shortens long runs.

The test suite executes every notebook with ``MM_DRAKE_SHORT_RUN=1``; a notebook asks
``ShortRun()`` and picks a shorter duration or fewer samples, so that the whole suite stays
fast while the notebooks run the same code as the command line.
"""

from __future__ import annotations

import os

__all__ = ["ShortRun", "SHORT_RUN_VARIABLE"]

SHORT_RUN_VARIABLE = "MM_DRAKE_SHORT_RUN"


def ShortRun() -> bool:
    """True when the environment asks for short runs (``MM_DRAKE_SHORT_RUN`` set, not 0)."""
    value = os.environ.get(SHORT_RUN_VARIABLE, "").strip().lower()
    return value not in ("", "0", "false", "no")
