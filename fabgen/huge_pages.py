"""numpy's transparent huge pages turned off for the processes fabgen runs itself.

numpy asks Linux for transparent huge pages (``madvise(MADV_HUGEPAGE)``) for every array
of 4 MB or more. Where the kernel backs a huge page with memory the host has not yet
given the guest (virtual machines that hand free memory back, such as Firecracker's),
touching a new array is slow: 480 MB took 1.6-5.3 s with huge pages and 0.17-0.19 s
without, and ``fabgen make`` of 10,000 panels spent a second on it (docs/benchmarks.md,
"Huge pages"). numpy reads ``NUMPY_MADVISE_HUGEPAGE`` when it is imported; a value the user
set is kept.

Only the command line calls :func:`prefer_small_pages` (for its own process and the sweep
workers it starts, which inherit the variable): a program importing fabgen keeps numpy's
setting.
"""

from __future__ import annotations

import os
import sys

__all__ = ["HUGE_PAGE_VARIABLE", "prefer_small_pages"]

#: The environment variable numpy reads at import (``0`` off, ``1`` on).
HUGE_PAGE_VARIABLE = "NUMPY_MADVISE_HUGEPAGE"


def prefer_small_pages() -> bool:
    """Turn numpy's huge pages off unless ``NUMPY_MADVISE_HUGEPAGE`` says otherwise.

    Sets the variable to ``0`` where it is unset (numpy reads it when first imported, and
    child processes inherit it); where numpy is imported already, its switch is set to the
    variable's value.

    Returns:
        Whether numpy will use huge pages.
    """
    wanted = _switched_on(os.environ.setdefault(HUGE_PAGE_VARIABLE, "0"))
    numpy = sys.modules.get("numpy")
    if numpy is not None:  # imported before: numpy has read the variable already
        core = getattr(numpy, "_core", None) or numpy.core  # numpy 2, numpy 1.26
        switch = getattr(core.multiarray, "_set_madvise_hugepage", None)
        if switch is not None:
            switch(wanted)
    return wanted


def _switched_on(value: str) -> bool:
    """The variable's value as numpy reads it (an integer, 0 off); numpy's default, on, for
    a value it cannot read."""
    try:
        return int(value) != 0
    except ValueError:
        return True
