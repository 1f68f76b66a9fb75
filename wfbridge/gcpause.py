"""The cyclic garbage collector paused while a large structure is made.

A read or a B-rep build makes many small objects that all stay; the collector's
passes over the growing heap made them slower than linear (docs/performance.md, "Scale").
Reference counting still frees everything else, and the collector runs again when
the block ends, also on an exception.
"""

from __future__ import annotations

import contextlib
import gc
from collections.abc import Iterator

__all__ = ["paused"]


@contextlib.contextmanager
def paused(active: bool = True) -> Iterator[None]:
    """Pause the collector for the block when ``active`` and it is running (a block
    inside another pause leaves it to the outer one)."""
    pause = active and gc.isenabled()
    if pause:
        gc.disable()
    try:
        yield
    finally:
        if pause:
            gc.enable()
