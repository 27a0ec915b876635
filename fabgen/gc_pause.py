"""The cyclic garbage collector paused while large JSON is built or parsed.

Making or reading a large FOLD text creates millions of lists and floats, none in a cycle;
every collection the collector starts meanwhile scans all of them, about half the time.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["gc_paused"]


@contextmanager
def gc_paused() -> Iterator[None]:
    """Pause the cyclic garbage collector for the ``with`` block (its state restored)."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
